"""Makes python/reflexstance importable for the experiment tests (the package lives in
python/, installable with `pip install -e python`)."""
import sys
from pathlib import Path

PYTHON_DIR = Path(__file__).resolve().parents[2] / "python"
if str(PYTHON_DIR) not in sys.path:
    sys.path.insert(0, str(PYTHON_DIR))
