"""The viewer's session, without viser: the ``Controller`` façade and the components it
hands its work to (see ``app.session.controller``)."""

from .controller import Controller
from .files import MAX_UPLOAD
from .inputs import UserError
from .mode import Mode
from .resolution import refined_iteration
from .snapshot import (
           CompareSnapshot,
           HandoverMark,
           RegionView,
           Snapshot,
           SnapshotMetrics,
)

__all__ = [
           "MAX_UPLOAD",
           "CompareSnapshot",
           "Controller",
           "HandoverMark",
           "Mode",
           "RegionView",
           "Snapshot",
           "SnapshotMetrics",
           "UserError",
           "refined_iteration",
]
