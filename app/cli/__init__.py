"""The ``sfc-viewer`` command line: the parser, the sub-commands, the sweep and figures.

    sfc-viewer [serve] [--host H] [--port P] [--scenario FILE]   the live viewer
    sfc-viewer run SCENARIO [--curve C] [--iteration K] [--start S] [--json]
    sfc-viewer bench [--iterations 6,8,10] [--fractions 0,0.3] [--repeat 3] [--floor]
    sfc-viewer iteration --side L --radius S
    sfc-viewer refine SCENARIO [--max-iteration K] [--strategy S] [--crossing C] [--json]
    sfc-viewer figure SCENARIO -o out.svg|out.png [--strategy S] [--numbers]
    sfc-viewer plot results.csv -o plot.png [--metric M] [--x fraction|count]
    sfc-viewer export SCENARIO [--ros out.yaml] [--movingai out.map] [--mcap run.mcap]
    sfc-viewer check PATH... [--workers N | --scheduler URL] [--junit out.xml] [--json]
    sfc-viewer sweep --curve C,... --strategy S,... --iteration 5 --blocked 0:0.4:0.05
                     --clustering 0,0.5 --runs 50 --seed 1 [--workers N | --scheduler URL] -o F
                     [--map-kind random|maze|rooms|recursive_division]

Bad input gets one line on stderr that names the field, and exit code 2; never a traceback.
"""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
