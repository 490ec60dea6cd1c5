"""The one error a campaign raises for bad input (a fault mix, a --set sweep, a seed range)."""

from __future__ import annotations

__all__ = ["CampaignError", "CaseFailedError", "require"]


class CampaignError(ValueError):
    """Bad campaign input; the message names the file:line:col or the option and its value."""


class CaseFailedError(CampaignError):
    """A case could not be run at all (a worker's copy differs, a bug in the referee); not a
    failed run, which is a row like any other."""


def require(module: str) -> None:
    """CampaignError naming the install command when an optional campaign library is absent."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CampaignError(
            f"campaigns need the '{module}' package: pip install 'arborist[campaign]' "
            "(distributed and pyarrow)"
        )
