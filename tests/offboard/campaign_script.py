"""scripts/px4_sitl_campaign.py loaded as a module, for the tests that call its functions."""

import importlib.util
import sys
from pathlib import Path


def load_campaign_script():
    path = Path(__file__).resolve().parents[2] / "scripts" / "px4_sitl_campaign.py"
    spec = importlib.util.spec_from_file_location("px4_sitl_campaign_script", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod
