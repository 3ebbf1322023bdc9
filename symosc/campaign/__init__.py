"""Campaigns: many closed loops from a TOML spec, on Dask, with a results table and an
HTML report (``symosc campaign``; schema in ``docs/campaigns.md``)."""

from symosc.campaign.engine import CampaignRun, run_campaign
from symosc.campaign.spec import CampaignSpec, Sample, parse_spec

__all__ = ["CampaignRun", "CampaignSpec", "Sample", "parse_spec", "run_campaign"]
