"""Compatibility name of the maps of :mod:`unicyclist.studies.campaign.report`."""

from __future__ import annotations

from unicyclist.studies.campaign.report import LABELS, failure_causes, success_maps

__all__ = ["LABELS", "failure_causes", "success_maps"]
