"""Results as pandas DataFrames, and tables written as CSV or Parquet by the file's extension.

pandas (and pyarrow for Parquet) are optional: `pip install 'reflexstance[frames]'`. Only
the functions here import them, when called; the rest of the package runs without.

Units are SI (rad, N, m, s, N.m; gains in the paper's 1/m, s/m, 1/N) and travel with the
frame in `frame.attrs["units"]` (column name -> unit, "" for dimensionless), which pandas
keeps through Parquet files. `units_in_names=True` writes them into the column names
instead ("theta [rad]"), for a CSV read by a person or another tool.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Iterable, Mapping, Sequence

#: Units of the sweep's columns (`reflexstance.sweep.COLUMNS`).
SWEEP_UNITS = {
    "kp": "1/m", "kv": "s/m", "tau": "s", "status": "", "peak_sway_rad": "rad", "settling_time_s": "s",
    "late_amplitude_rad": "rad", "sigma_fit": "1/s", "omega_fit": "rad/s", "lambda_re": "1/s",
    "lambda_im": "rad/s", "kp_min": "1/m", "K_ankle": "N.m/rad", "fell_at": "s",
}


def pandas():
    """The pandas module, or ImportError naming the extra that installs it."""
    try:
        import pandas as pd
    except ImportError as error:
        raise ImportError("results as DataFrames need pandas: pip install 'reflexstance[frames]' "
                          "(or pip install pandas)") from error
    return pd


_MODEL_UNITS: dict[str, str] | None = None


def model_units() -> dict[str, str]:
    """Unit of every model variable, from the native module's table or, in the source tree
    without it, from the repository's modelDescription.xml (the same table, generated)."""
    global _MODEL_UNITS
    if _MODEL_UNITS is None:
        try:
            from . import _native
            _MODEL_UNITS = {row[0]: row[3] for row in _native.variables()}
        except ImportError:
            import xml.etree.ElementTree as ET

            root = Path(__file__).resolve().parents[2] / "modelDescription.xml"
            _MODEL_UNITS = {v.get("name"): (v[0].get("unit") or "") if len(v) else ""
                            for v in ET.parse(root).getroot().iter("ScalarVariable")}
    return _MODEL_UNITS


def run_frame(time: Sequence[float], columns: Mapping[str, Sequence[float]], units: Mapping[str, str] | None = None,
              attrs: Mapping | None = None, units_in_names: bool = False):
    """A DataFrame of one run: the time [s] as index named "time", one column per variable,
    units from `units` or the model's table; `attrs` added to frame.attrs."""
    pd = pandas()
    known = model_units() if units is None else dict(units)
    names = list(columns)
    unit_of = {name: known.get(name, "") for name in names}
    data = {(_with_unit(n, unit_of[n]) if units_in_names else n): columns[n] for n in names}
    frame = pd.DataFrame(data, index=pd.Index(time, name="time [s]" if units_in_names else "time"))
    frame.attrs.update(dict(attrs or {}))
    frame.attrs["units"] = dict(unit_of, time="s")
    return frame


def rows_frame(rows: Iterable[Mapping], columns: Sequence[str] | None = None, units: Mapping[str, str] | None = None,
               units_in_names: bool = False):
    """A DataFrame of table rows (dicts), in `columns` order; units in attrs["units"]."""
    pd = pandas()
    rows = list(rows)
    columns = list(columns if columns is not None else (rows[0].keys() if rows else []))
    units = dict(SWEEP_UNITS if units is None else units)
    unit_of = {c: units.get(c, "") for c in columns}
    frame = pd.DataFrame([[r[c] for c in columns] for r in rows], columns=columns)
    if units_in_names:
        frame.columns = [_with_unit(c, unit_of[c]) for c in columns]
    frame.attrs["units"] = unit_of
    return frame


#: Units of the experiments' summary entries by name, then by the name's suffix.
SUMMARY_UNITS = dict(SWEEP_UNITS, h="s", sigma_envelope="1/s", omega_crossings="rad/s", fit_t_start="s",
                     fit_t_stop="s", fit_rms_residual="", sigma_rel_error="", omega_rel_error="", overshoot="")
_SUFFIX_UNITS = (("_rad", "rad"), ("_deg", "deg"), ("_Nm", "N.m"), ("_s", "s"), ("_Hz", "Hz"), ("_rad_s", "rad/s"))


def summary_unit(name: str) -> str:
    """The unit of an experiment summary's entry ("" where it has none or is not known)."""
    if name in SUMMARY_UNITS:
        return SUMMARY_UNITS[name]
    for suffix, unit in sorted(_SUFFIX_UNITS, key=lambda su: -len(su[0])):
        if name.endswith(suffix):
            return unit
    return ""


def summary_frame(summaries):
    """The scalar entries of one or more experiment summaries (the dicts `experiments.pulse`,
    `step`, `sine`, ... return) as a DataFrame, one row per summary; the run, arrays and
    nested tables left out; units in attrs["units"]."""
    import numbers

    if isinstance(summaries, Mapping):
        summaries = [summaries]
    summaries = list(summaries)
    columns: list[str] = []
    for s in summaries:
        for key, value in s.items():
            if key not in columns and (isinstance(value, (numbers.Number, str, bool)) or value is None):
                columns.append(key)
    pd = pandas()
    frame = pd.DataFrame([[s.get(c) for c in columns] for s in summaries], columns=columns)
    frame.attrs["units"] = {c: summary_unit(c) for c in columns}
    return frame


def _with_unit(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


FORMATS = (".csv", ".parquet")


def table_format(path: str | Path) -> str:
    """The format a table file's extension names (".csv" or ".parquet"); ValueError for
    another, so that a long run can refuse a bad name before it starts."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{path}: the extension says the format, one of {', '.join(FORMATS)}")
    return suffix


def write_table(table, path: str | Path, columns: Sequence[str] | None = None) -> Path:
    """Writes a DataFrame, or a list of row dicts, to `path`: CSV for .csv, Parquet (pyarrow)
    for .parquet; another extension is refused. Rows go to CSV without pandas."""
    path = Path(path)
    suffix = table_format(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    is_frame = hasattr(table, "to_csv")
    if suffix == ".csv" and not is_frame:
        rows = list(table)
        fields = list(columns if columns is not None else (rows[0].keys() if rows else []))
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(rows)
        return path
    frame = table if is_frame else rows_frame(table, columns)
    if suffix == ".csv":
        frame.to_csv(path, index=frame.index.name is not None)
    else:
        try:
            import pyarrow  # noqa: F401
        except ImportError as error:
            raise ImportError(f"{path}: Parquet needs pyarrow: pip install 'reflexstance[frames]' "
                              "(or pip install pyarrow)") from error
        frame.to_parquet(path, index=frame.index.name is not None)
    return path


def read_table(path: str | Path):
    """A table written by `write_table` as a DataFrame (units kept from Parquet; a CSV has
    none but the sweep's, which are known by name)."""
    pd = pandas()
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        return pd.read_parquet(path)
    frame = pd.read_csv(path)
    if set(frame.columns) <= set(SWEEP_UNITS):
        frame.attrs["units"] = {c: SWEEP_UNITS[c] for c in frame.columns}
    return frame


def same_value(a, b) -> bool:
    """Equal, or both NaN."""
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))
