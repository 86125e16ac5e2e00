"""A smoothed run as documents: the ``smooth`` command's JSON and CSV, which the viewer's
trajectory downloads write too (the CLI and the viewer each call this; neither imports the
other)."""

from __future__ import annotations

from pathlib import Path


def smooth_document(pairs, d: float = 1.0) -> dict:
    """The smooth command's JSON: samples, certificate and fallbacks in metres for a cell of
    side ``d``; one agent's at the top level, several agents' as ``agents``, a list."""
    def one(traj, cert) -> dict:
        three = traj.samples.shape[1] == 8  # a drone's (``arc3d``): x, y, z, tangent, ...
        doc = {"samples": traj.scaled(d).tolist(),
               "gear": traj.gears.tolist(),
               "certificate": cert.scaled(d).as_dict(),
               "fallbacks": [{**f.as_dict(), "x": f.x * d, "y": f.y * d,
                              **({"z": f.z * d} if three else {})}
                             for f in traj.fallbacks]}
        if three:
            from sfc_core.trajectory.arc3d import COLUMNS

            doc = {"dim": 3, "columns": list(COLUMNS), **doc}
        return doc
    docs = [one(t, c) for t, c in pairs]
    return docs[0] if len(docs) == 1 else {"agents": docs}


def write_samples_csv(pairs, out: Path, d: float = 1.0) -> None:
    """The samples as CSV, one row each: x, y, heading, curvature, s, gear; with several
    agents an ``agent`` column first."""
    import numpy as np

    from app.outputs import write_atomic

    several = len(pairs) > 1
    columns = "x,y,z,tx,ty,tz,curvature,s" if pairs and pairs[0][0].samples.shape[1] == 8 \
        else "x,y,heading,curvature,s"
    head = ("agent," if several else "") + columns + ",gear\n"

    def write(tmp: Path) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(head)
            for i, (traj, _) in enumerate(pairs):
                table = np.column_stack([traj.scaled(d), traj.gears])
                fmt = ["%.9g"] * traj.samples.shape[1] + ["%d"]
                if several:
                    table = np.column_stack([np.full(len(table), i), table])
                    fmt = ["%d"] + fmt
                np.savetxt(fh, table, fmt=fmt, delimiter=",")

    write_atomic(out, write)
