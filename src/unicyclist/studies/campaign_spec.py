"""Compatibility name of :mod:`unicyclist.studies.campaign.spec` (the campaign spec)."""

from __future__ import annotations

from unicyclist.studies.campaign.spec import (
    EXAMPLE,
    QUANTITIES,
    CampaignError,
    CampaignSpec,
    Distribution,
    Run,
    Success,
    load_campaign,
    loads_campaign,
)

__all__ = [
    "EXAMPLE",
    "QUANTITIES",
    "CampaignError",
    "CampaignSpec",
    "Distribution",
    "Run",
    "Success",
    "load_campaign",
    "loads_campaign",
]
