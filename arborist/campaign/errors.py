"""The one error a campaign raises for bad input (a fault mix, a --set sweep, a seed range)."""

from __future__ import annotations

__all__ = ["CampaignError"]


class CampaignError(ValueError):
    """Bad campaign input; the message names the file:line:col or the option and its value."""
