"""The ``rolling_shutter`` sensor's parameters: one schema, one resolver.

`SENSOR_PARAMS` is the single home of each parameter's name, type, unit, default and
meaning.  The XML reader (`rssim.description.scene`) and the Mitsuba plugin
(`rssim.backend.rolling_shutter`) both turn raw values into a `ResolvedSensor` through
`resolve_sensor`, so defaults and validation cannot drift apart; the plugin's class
docstring (`rst_table`) and the README table (`markdown_table`, checked by a test) are
generated from it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import RssimError
from .camera import FOV_AXES, check_distortion, intrinsics
from . import timing as T
from .timing import SensorTiming


@dataclass(frozen=True)
class SensorParam:
    """One parameter.  ``default`` None: derived from others (``shown`` says how)."""

    name: str
    kind: str  # "float" or "string"
    unit: str
    default: float | str | None
    doc: str
    shown: str | None = None  # the default as documentation writes it

    @property
    def shown_default(self) -> str:
        if self.shown is not None:
            return self.shown
        return f"`{self.default}`" if self.kind == "string" else f"{self.default:g}"


SENSOR_PARAMS: tuple[SensorParam, ...] = (
    SensorParam("fov", "float", "degrees", 39.3077, "field of view along `fov_axis`"),
    SensorParam("fov_axis", "string", "–", "x", f"{', '.join(f'`{a}`' for a in FOV_AXES)}"),
    SensorParam("k1", "float", "–", 0.0,
                "radial lens distortion (OpenCV): pixel = K x (1 + k1 r² + k2 r⁴), x = (X/Z, Y/Z); "
                "shared by every stream and the ground truth; a lens that folds the image before "
                "the film corner is an error; recorded as meta.json `distortion`"),
    SensorParam("k2", "float", "–", 0.0, "the r⁴ term of the radial distortion (with `k1`)"),
    SensorParam("near_clip", "float", "scene units", 1e-2, "near clip distance along the optical axis"),
    SensorParam("far_clip", "float", "scene units", 1e4, "far clip distance along the optical axis"),
    SensorParam("frame_rate", "float", "1/s", T.DEFAULT_FRAME_RATE, "frame k is centred at k / frame_rate"),
    SensorParam("exposure_time", "float", "s", T.DEFAULT_EXPOSURE_TIME, "t_e (`rs_blur`, `gs_blur`), at most 1/frame_rate"),
    SensorParam("gs_exposure_time", "float", "s", T.DEFAULT_GS_EXPOSURE_TIME,
                "t_gs (`gs_sharp`, `rs_sharp`, `gs_sharp_first/last`)"),
    SensorParam("line_time", "float", "s", None, "t_r; give this **or** `readout_time`",
                shown="readout_time / M"),
    SensorParam("readout_time", "float", "s", None, "M * t_r, at most 1/frame_rate",
                shown=f"{T.DEFAULT_READOUT_TIME:g}"),
    SensorParam("readout_direction", "string", "–", T.DEFAULT_DIRECTION,
                "or `bottom_to_top`, `left_to_right`, `right_to_left` (columns: M = width)"),
)
PARAMS_BY_NAME = {p.name: p for p in SENSOR_PARAMS}
#: the parameters only a rolling-shutter camera has (a ``perspective`` sensor has none)
TIMING_KEYS = ("frame_rate", "exposure_time", "gs_exposure_time", "line_time", "readout_time",
               "readout_direction")


@dataclass(frozen=True)
class ResolvedSensor:
    """The sensor's parameters after defaults and validation."""

    timing: SensorTiming
    fov: float
    fov_axis: str
    distortion: tuple[float, float]
    near_clip: float
    far_clip: float
    K: np.ndarray  # (3, 3) pixels, OpenCV


def resolve_sensor(values: dict, width: int, height: int, where: str = "sensor") -> ResolvedSensor:
    """Typed raw values (name -> float/str, absent = default) -> `ResolvedSensor`.

    ``where`` names the element in messages.  Every rule of the schema lives here.
    """
    unknown = sorted(set(values) - set(PARAMS_BY_NAME))
    if unknown:
        raise RssimError(f"{where}: unknown rolling_shutter parameter {unknown[0]!r}")

    def get(name: str):
        return values.get(name, PARAMS_BY_NAME[name].default)

    for name, v in values.items():
        if PARAMS_BY_NAME[name].kind == "float" and not np.isfinite(float(v)):
            raise RssimError(f"{where}: {name} must be a finite number, got {v}")
    timing = SensorTiming.from_params(
        width, height, frame_rate=float(get("frame_rate")), exposure_time=float(get("exposure_time")),
        gs_exposure_time=float(get("gs_exposure_time")),
        line_time=None if get("line_time") is None else float(get("line_time")),
        readout_time=None if get("readout_time") is None else float(get("readout_time")),
        readout_direction=str(get("readout_direction")), where=where)
    fov, fov_axis = float(get("fov")), str(get("fov_axis"))
    if fov_axis not in FOV_AXES:
        raise RssimError(f"{where}: unknown fov_axis {fov_axis!r} (expected one of {', '.join(FOV_AXES)})")
    K = intrinsics(fov, fov_axis, width, height, where)  # validates fov
    distortion = (float(get("k1")), float(get("k2")))
    check_distortion(*distortion, K, width, height, where)
    near, far = float(get("near_clip")), float(get("far_clip"))
    if not (0 < near < far):
        raise RssimError(f"{where}: need 0 < near_clip < far_clip, got {near}, {far}")
    return ResolvedSensor(timing, fov, fov_axis, distortion, near, far, K)


def markdown_table() -> str:
    """The README's table of the sensor's parameters (tests compare the two)."""
    rows = ["| name | type | unit | default | meaning |", "|---|---|---|---|---|"]
    rows += [f"| `{p.name}` | {p.kind} | {p.unit} | {p.shown_default} | {p.doc} |" for p in SENSOR_PARAMS]
    return "\n".join(rows)


def rst_table() -> str:
    """The plugin docstring's parameter table (reStructuredText list-table, as Mitsuba's)."""
    out = [".. list-table::", "   :header-rows: 1", "", "   * - Parameter", "     - Type", "     - Unit",
           "     - Default", "     - Description"]
    for p in SENSOR_PARAMS:
        out += [f"   * - {p.name}", f"     - {p.kind}", f"     - {p.unit}", f"     - {p.shown_default}",
                f"     - {p.doc}"]
    return "\n".join(out)
