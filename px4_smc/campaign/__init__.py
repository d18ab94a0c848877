"""Monte Carlo campaigns: many flights over sampled vehicles, winds and sensors, every controller on
the same samples (common random numbers), summarised as target shares, percentiles and sensitivities."""

from .flight import Sample, draw_sample, fly_sample
from .runner import CampaignRun, run_campaign
from .spec import PARAMETERS, CampaignSpec, load_spec
from .summary import summarise

__all__ = ["PARAMETERS", "CampaignSpec", "load_spec", "Sample", "draw_sample", "fly_sample", "CampaignRun",
           "run_campaign", "summarise"]
