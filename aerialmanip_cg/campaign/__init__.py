"""Robustness campaigns: thousands of dispersed runs, their table, statistics and figures."""

from aerialmanip_cg.campaign.engine import CampaignResult, replay, run_campaign
from aerialmanip_cg.campaign.spec import Campaign, CampaignError, load_campaign

__all__ = ["Campaign", "CampaignError", "CampaignResult", "load_campaign", "replay", "run_campaign"]
