"""Monte Carlo campaigns: a spec of varied scenario fields, run in chunks on Dask.

    >>> from ppcrl.campaign import run_campaign          # doctest: +SKIP
    >>> run_campaign("robustness", Path("runs/robustness"))  # doctest: +SKIP

See `ppcrl.campaign.spec` for the spec format and `ppcrl.campaign.plan` for how each
run's seed and values derive from (spec, run index).
"""

from ppcrl.campaign.plan import Plan, prepare
from ppcrl.campaign.runner import load_plan, run_campaign
from ppcrl.campaign.spec import CampaignSpec, builtin_campaigns, parse_spec

__all__ = [
    "CampaignSpec",
    "Plan",
    "builtin_campaigns",
    "load_plan",
    "parse_spec",
    "prepare",
    "run_campaign",
]
