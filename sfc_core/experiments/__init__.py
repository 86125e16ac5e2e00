"""Experiments on the planner, each a table from runs: ``sweep`` (paired sweeps over density,
curves and strategies), ``refine`` (the iteration against the sealed area, the paper's tight
spaces) and ``bench`` (the speed figures of ``sfc-viewer bench``).  Import the module you
need: nothing is loaded here, so the CLI's start stays cheap."""
