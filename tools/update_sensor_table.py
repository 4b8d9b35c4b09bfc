"""Rewrite docs/rendering.md's rolling_shutter parameter table from its one home,
rssim/description/sensor_params.py (tests/test_house.py checks they agree)."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from rssim.description.sensor_params import markdown_table  # noqa: E402

readme = ROOT / "docs" / "rendering.md"
text = readme.read_text()
start = text.index("| name | type | unit | default | meaning |")
end = text.index("\n\n", start)
readme.write_text(text[:start] + markdown_table() + text[end:])
print(f"updated {readme}")
