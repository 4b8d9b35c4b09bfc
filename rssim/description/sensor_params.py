"""The ``rolling_shutter`` sensor's parameters: one schema, one resolver.

`SENSOR_PARAMS` is the single home of each parameter's name, type, unit, default and
meaning.  The XML reader (`rssim.description.scene`) and the Mitsuba plugin
(`rssim.backend.rolling_shutter`) both turn raw values into a `ResolvedSensor` through
`resolve_sensor`, so defaults and validation cannot drift apart; the plugin's class
docstring (`rst_table`) and the README table (`markdown_table`, checked by a test) are
generated from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import RssimError
from . import timing as T
from .camera import FOV_AXES, check_distortion, horizontal_fov, intrinsics
from .timing import SensorTiming

#: Mitsuba's default when a camera gives neither fov nor focal_length
DEFAULT_FOCAL_LENGTH = "50mm"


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
    SensorParam(
        "fov",
        "float",
        "degrees",
        None,
        "field of view along `fov_axis` (give this or `focal_length`)",
        shown="from focal_length",
    ),
    SensorParam("fov_axis", "string", "–", "x", f"{', '.join(f'`{a}`' for a in FOV_AXES)}"),
    SensorParam(
        "focal_length",
        "string",
        "35 mm equiv.",
        DEFAULT_FOCAL_LENGTH,
        "instead of `fov`: a 35 mm film equivalent focal length (`50mm`), applied to the film "
        "diagonal, as Mitsuba's perspective camera",
        shown=f"`{DEFAULT_FOCAL_LENGTH}`",
    ),
    SensorParam(
        "principal_point_offset_x",
        "float",
        "film widths",
        0.0,
        "principal point right of the film centre by this fraction of the width (Mitsuba's sign: "
        "c_x = W (1/2 - offset))",
    ),
    SensorParam(
        "principal_point_offset_y",
        "float",
        "film heights",
        0.0,
        "principal point offset along y, c_y = H (1/2 - offset)",
    ),
    SensorParam(
        "k1",
        "float",
        "–",
        0.0,
        "radial lens distortion (OpenCV): pixel = K x (1 + k1 r² + k2 r⁴), x = (X/Z, Y/Z); "
        "shared by every stream and the ground truth; a lens that folds the image before "
        "the film corner is an error; recorded as meta.json `distortion`",
    ),
    SensorParam("k2", "float", "–", 0.0, "the r⁴ term of the radial distortion (with `k1`)"),
    SensorParam(
        "near_clip", "float", "scene units", 1e-2, "near clip distance along the optical axis"
    ),
    SensorParam(
        "far_clip", "float", "scene units", 1e4, "far clip distance along the optical axis"
    ),
    SensorParam(
        "aperture_radius",
        "float",
        "scene units",
        0.0,
        "thin-lens aperture radius (depth of field on every stream; 0 = pinhole); `thinlens` scenes set it",
    ),
    SensorParam(
        "focus_distance",
        "float",
        "scene units",
        None,
        "distance of the plane in focus along the optical axis (thin lens)",
        shown="far_clip",
    ),
    SensorParam(
        "frame_rate", "float", "1/s", T.DEFAULT_FRAME_RATE, "frame k is centred at k / frame_rate"
    ),
    SensorParam(
        "exposure_time",
        "float",
        "s",
        T.DEFAULT_EXPOSURE_TIME,
        "t_e (`rs_blur`, `gs_blur`), at most 1/frame_rate",
    ),
    SensorParam(
        "gs_exposure_time",
        "float",
        "s",
        T.DEFAULT_GS_EXPOSURE_TIME,
        "t_gs (`gs_sharp`, `rs_sharp`, `gs_sharp_first/last`)",
    ),
    SensorParam(
        "line_time",
        "float",
        "s",
        None,
        "t_r; give this **or** `readout_time`",
        shown="readout_time / M",
    ),
    SensorParam(
        "readout_time",
        "float",
        "s",
        None,
        "M * t_r, at most 1/frame_rate",
        shown=f"{T.DEFAULT_READOUT_TIME:g}",
    ),
    SensorParam(
        "readout_direction",
        "string",
        "–",
        T.DEFAULT_DIRECTION,
        "or `bottom_to_top`, `left_to_right`, `right_to_left` (columns: M = width)",
    ),
)
PARAMS_BY_NAME = {p.name: p for p in SENSOR_PARAMS}
#: Parameters of Mitsuba's perspective/thinlens cameras that cannot matter for rssim's
#: renders (the shutter is rssim's own; RGB variants have no spectral response): accepted
#: with a one-line note, never rejected
IGNORED_PARAMS = {
    "shutter_open": "rssim sets each line's exposure window itself",
    "shutter_close": "rssim sets each line's exposure window itself",
    "srf": "RGB variants have no sensor response function",
}
#: the parameters only a rolling-shutter camera has (a ``perspective`` sensor has none)
TIMING_KEYS = (
    "frame_rate",
    "exposure_time",
    "gs_exposure_time",
    "line_time",
    "readout_time",
    "readout_direction",
)


@dataclass(frozen=True)
class ResolvedSensor:
    """The sensor's parameters after defaults and validation."""

    timing: SensorTiming
    fov: float  # along x, degrees (any fov_axis or focal_length resolved)
    principal_point: tuple[float, float]  # Mitsuba's offsets, fractions of the film size
    distortion: tuple[float, float]
    near_clip: float
    far_clip: float
    aperture_radius: float
    focus_distance: float
    K: np.ndarray  # (3, 3) pixels, OpenCV

    def plugin_values(self) -> dict:
        """The canonical parameter set handed to the rolling_shutter plugin (which resolves
        it again with `resolve_sensor`: the same result by construction)."""
        t = self.timing
        return {
            "fov": self.fov,
            "fov_axis": "x",
            "principal_point_offset_x": self.principal_point[0],
            "principal_point_offset_y": self.principal_point[1],
            "k1": self.distortion[0],
            "k2": self.distortion[1],
            "near_clip": self.near_clip,
            "far_clip": self.far_clip,
            "aperture_radius": self.aperture_radius,
            "focus_distance": self.focus_distance,
            "frame_rate": t.frame_rate,
            "exposure_time": t.exposure_time,
            "gs_exposure_time": t.gs_exposure_time,
            "line_time": t.line_time,
            "readout_direction": t.readout_direction,
        }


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
        if PARAMS_BY_NAME[name].kind == "float" and v is not None and not np.isfinite(float(v)):
            raise RssimError(f"{where}: {name} must be a finite number, got {v}")
    timing = SensorTiming.from_params(
        width,
        height,
        frame_rate=float(get("frame_rate")),
        exposure_time=float(get("exposure_time")),
        gs_exposure_time=float(get("gs_exposure_time")),
        line_time=None if get("line_time") is None else float(get("line_time")),
        readout_time=None if get("readout_time") is None else float(get("readout_time")),
        readout_direction=str(get("readout_direction")),
        where=where,
    )
    fov_axis = str(get("fov_axis"))
    if fov_axis not in FOV_AXES:
        raise RssimError(
            f"{where}: unknown fov_axis {fov_axis!r} (expected one of {', '.join(FOV_AXES)})"
        )
    if "fov" in values and "focal_length" in values:
        raise RssimError(f"{where}: give either fov or focal_length, not both")
    if "fov" in values:
        fov = horizontal_fov(float(values["fov"]), fov_axis, width, height, where)
    else:
        fov = horizontal_fov(
            focal_length_fov(str(get("focal_length")), where), "diagonal", width, height, where
        )
    pp = (float(get("principal_point_offset_x")), float(get("principal_point_offset_y")))
    K = intrinsics(fov, "x", width, height, where, principal_point=pp)
    distortion = (float(get("k1")), float(get("k2")))
    check_distortion(*distortion, K, width, height, where)
    near, far = float(get("near_clip")), float(get("far_clip"))
    if not (0 < near < far):
        raise RssimError(f"{where}: need 0 < near_clip < far_clip, got {near}, {far}")
    aperture = float(get("aperture_radius"))
    focus = far if get("focus_distance") is None else float(get("focus_distance"))
    if aperture < 0 or not focus > 0:
        raise RssimError(
            f"{where}: need aperture_radius >= 0 and focus_distance > 0, got {aperture}, {focus}"
        )
    return ResolvedSensor(timing, fov, pp, distortion, near, far, aperture, focus, K)


def focal_length_fov(text: str, where: str = "sensor") -> float:
    """Diagonal field of view (degrees) of a 35 mm film equivalent focal length, Mitsuba's
    rule: the 36 x 24 mm frame's diagonal at that focal length (``50mm`` -> 46.8 deg)."""
    try:
        f = float(text.strip().removesuffix("mm"))
    except ValueError:
        raise RssimError(f"{where}: focal_length {text!r} is not a length like 50mm")
    if not (f > 0 and math.isfinite(f)):
        raise RssimError(f"{where}: focal_length must be positive, got {text!r}")
    return math.degrees(2 * math.atan(math.hypot(36.0, 24.0) / (2 * f)))


def markdown_table() -> str:
    """The README's table of the sensor's parameters (tests compare the two)."""
    rows = ["| name | type | unit | default | meaning |", "|---|---|---|---|---|"]
    rows += [
        f"| `{p.name}` | {p.kind} | {p.unit} | {p.shown_default} | {p.doc} |" for p in SENSOR_PARAMS
    ]
    return "\n".join(rows)


def rst_table() -> str:
    """The plugin docstring's parameter table (reStructuredText list-table, as Mitsuba's)."""
    out = [
        ".. list-table::",
        "   :header-rows: 1",
        "",
        "   * - Parameter",
        "     - Type",
        "     - Unit",
        "     - Default",
        "     - Description",
    ]
    for p in SENSOR_PARAMS:
        out += [
            f"   * - {p.name}",
            f"     - {p.kind}",
            f"     - {p.unit}",
            f"     - {p.shown_default}",
            f"     - {p.doc}",
        ]
    return "\n".join(out)
