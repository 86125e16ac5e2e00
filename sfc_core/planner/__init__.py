"""The planner of Wakode & Sinha, "Online Obstacle evasion with Space-Filling Curves":
Algorithm 1 as a resumable stepper on one curve (``stepper``), the paper's region-by-region
handover on a mosaic (``handover``), K agents on one clock (``agents``), and the events
they log (``events``).  Both runs end
with every free cell connected to the start visited (Lemma 1).

The compiled loop and searches are in ``sfc_core.kernels``; the rules' names are in
``sfc_core.strategies``."""

from .agents import AgentStatus, MultiAgentPlanner, TeamLog, plan_agents
from .events import Event, EventKind, EventLog, narrate
from .handover import Handover, HandoverPlanner, plan_handover
from .stepper import OnlineEvasionPlanner, Stepper, frontier_mask, plan

__all__ = ["AgentStatus", "MultiAgentPlanner", "TeamLog", "plan_agents", "Event", "EventKind", "EventLog", "Handover", "HandoverPlanner",
           "OnlineEvasionPlanner", "Stepper", "frontier_mask", "narrate",
           "plan", "plan_handover"]
