"""The one pipeline from a run to what is shown of it, below the three front ends.

    app.pipeline.record     a run's frames as a GIF or MP4 (``record``, the Record button)
    app.pipeline.replay     a run as one self-contained HTML replay on viser's serializer
                            (``share``, the Share button, the notebook's ``app.share``)
    app.pipeline.documents  a smoothed run as JSON and CSV (``smooth``, the downloads)

The front ends are the command line (``app.cli``), the viewer (``app.viewer``, ``app.gui``)
and the notebook API (``app.share``).  Each calls down into this package, ``app.session`` and
``app.scene``; none imports another, and nothing here imports a front end
(``tests/test_front_ends.py`` holds this).
"""
