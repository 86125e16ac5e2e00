"""The viser GUI: the panel (``Panel``), built of one module per tab."""

from .panel import Panel

__all__ = ["Panel"]
