"""Shutter timing: when each sensor line of each stream is exposed.

Pure numpy, no drjit: this is the contract of `docs/conventions.md` in code.

* Frame k is centred at ``t_k = k / frame_rate``.
* A *line* is a row (``top_to_bottom`` / ``bottom_to_top``) or a column
  (``left_to_right`` / ``right_to_left``) of the full film, counted in output-image
  coordinates; M is the number of lines.
* Rolling line i of frame k is centred at ``c_i = t_k + (i - (M-1)/2) * line_time`` and
  exposed over ``[c_i - T/2, c_i + T/2]``; global streams expose every line over the
  same window centred at ``t_k`` (or at ``c_0`` / ``c_{M-1}`` for the first/last variants).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import RssimError

DIRECTIONS = ("top_to_bottom", "bottom_to_top", "left_to_right", "right_to_left")

#: The BS-RSCD rig's timing, the defaults of the ``rolling_shutter`` sensor
#: (`rssim.description.sensor_params`): 15 fps, RS exposure 16 ms, GS exposure 2 ms, and a
#: frame read out in roughly 16 ms when a scene gives neither line_time nor readout_time.
DEFAULT_FRAME_RATE = 15.0
DEFAULT_EXPOSURE_TIME = 0.016
DEFAULT_GS_EXPOSURE_TIME = 0.002
DEFAULT_READOUT_TIME = 0.016
DEFAULT_DIRECTION = "top_to_bottom"


@dataclass(frozen=True)
class StreamSpec:
    """What one output stream integrates.

    rolling: lines are staggered by ``line_time`` (else every line shares one window).
    exposure: ``"rs"`` uses ``exposure_time`` (t_e), ``"gs"`` uses ``gs_exposure_time``.
    centre: ``"frame"`` (t_k), ``"first"`` (c_0) or ``"last"`` (c_{M-1}); global only.
    """

    name: str
    rolling: bool
    exposure: str
    centre: str = "frame"


STREAMS: dict[str, StreamSpec] = {
    s.name: s
    for s in (
        StreamSpec("rs_blur", True, "rs"),
        StreamSpec("gs_sharp", False, "gs"),
        StreamSpec("rs_sharp", True, "gs"),
        StreamSpec("gs_blur", False, "rs"),
        StreamSpec("gs_sharp_first", False, "gs", "first"),
        StreamSpec("gs_sharp_last", False, "gs", "last"),
    )
}
DEFAULT_STREAMS = ("rs_blur", "gs_sharp")


def parse_streams(text: str) -> tuple[str, ...]:
    """``"rs_blur,gs_sharp"`` -> names, validated, duplicates removed in order."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise RssimError(f"--streams {text!r}: give at least one stream")
    for n in names:
        if n not in STREAMS:
            raise RssimError(f"--streams: unknown stream {n!r} (known: {', '.join(STREAMS)})")
    return tuple(dict.fromkeys(names))


def sample_times(start, exposure, stratum, xi, strata):
    """A sample's time inside its window ``[start, start + exposure]``: stratum ``stratum``
    of ``strata`` equal strata, at ``xi`` in [0, 1) within it,
    ``t = start + (stratum + xi) / strata * exposure``.  numpy or drjit arrays alike: the
    one formula of the renderer's one-pass and sliced paths and of the sensor plugin."""
    return start + (stratum + xi) / strata * exposure


def line_index(x, y, direction: str, width: int, height: int, floor=np.floor):
    """Line index of full-film coordinates (x right, y down; continuous values are floored)
    along ``direction``.  numpy arrays, or drjit ones with ``floor=dr.floor`` (the sensor
    plugin): one formula for both."""
    if direction == "top_to_bottom":
        return floor(y)
    if direction == "bottom_to_top":
        return height - 1 - floor(y)
    if direction == "left_to_right":
        return floor(x)
    return width - 1 - floor(x)


@dataclass(frozen=True)
class SensorTiming:
    """Timing of a rolling-shutter sensor (all times in seconds).

    ``width``/``height`` are the full film size in pixels; the number of lines M is
    ``height`` for vertical scans and ``width`` for horizontal ones.
    """

    width: int
    height: int
    frame_rate: float
    exposure_time: float
    gs_exposure_time: float
    line_time: float
    readout_direction: str

    @classmethod
    def from_params(
        cls,
        width: int,
        height: int,
        frame_rate: float = DEFAULT_FRAME_RATE,
        exposure_time: float = DEFAULT_EXPOSURE_TIME,
        gs_exposure_time: float = DEFAULT_GS_EXPOSURE_TIME,
        line_time: float | None = None,
        readout_time: float | None = None,
        readout_direction: str = DEFAULT_DIRECTION,
        where: str = "sensor",
    ) -> SensorTiming:
        """Build and validate; ``where`` names the element in error messages."""
        if readout_direction not in DIRECTIONS:
            raise RssimError(
                f"{where}: unknown readout_direction {readout_direction!r} "
                f"(expected one of {', '.join(DIRECTIONS)})"
            )
        if width <= 0 or height <= 0:
            raise RssimError(f"{where}: film size must be positive, got {width}x{height}")
        m = height if readout_direction in DIRECTIONS[:2] else width
        for name, v in (
            ("frame_rate", frame_rate),
            ("exposure_time", exposure_time),
            ("gs_exposure_time", gs_exposure_time),
        ):
            if not np.isfinite(v) or v <= 0:
                raise RssimError(f"{where}: {name} must be positive, got {v}")
        if line_time is not None and readout_time is not None:
            raise RssimError(f"{where}: give either line_time or readout_time, not both")
        if readout_time is not None:
            if not np.isfinite(readout_time) or readout_time < 0:
                raise RssimError(f"{where}: readout_time must be >= 0, got {readout_time}")
            line_time = readout_time / m
        elif line_time is None:
            line_time = DEFAULT_READOUT_TIME / m
        if not np.isfinite(line_time) or line_time < 0:
            raise RssimError(f"{where}: line_time must be >= 0, got {line_time}")
        period = 1.0 / frame_rate
        tol = 1e-12
        if exposure_time > period + tol:
            raise RssimError(
                f"{where}: exposure_time {exposure_time} s is longer than the frame period "
                f"{period:.6g} s (frame_rate {frame_rate})"
            )
        if gs_exposure_time > period + tol:
            raise RssimError(
                f"{where}: gs_exposure_time {gs_exposure_time} s is longer than the frame "
                f"period {period:.6g} s"
            )
        if m * line_time > period + tol:
            raise RssimError(
                f"{where}: readout of {m} lines x {line_time:.6g} s = {m * line_time:.6g} s is "
                f"longer than the frame period {period:.6g} s"
            )
        return cls(
            int(width),
            int(height),
            float(frame_rate),
            float(exposure_time),
            float(gs_exposure_time),
            float(line_time),
            readout_direction,
        )

    # ---- geometry of lines -------------------------------------------------------
    @property
    def vertical(self) -> bool:
        """True when lines are rows (the scan moves vertically)."""
        return self.readout_direction in DIRECTIONS[:2]

    @property
    def num_lines(self) -> int:
        """M: rows for vertical scans, columns for horizontal ones."""
        return self.height if self.vertical else self.width

    @property
    def readout_time(self) -> float:
        return self.num_lines * self.line_time

    @property
    def frame_period(self) -> float:
        return 1.0 / self.frame_rate

    def line_of_pixel(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Line index (int64) of full-film pixel coordinates (x right, y down)."""
        return line_index(
            np.asarray(x), np.asarray(y), self.readout_direction, self.width, self.height
        ).astype(np.int64)

    # ---- time ----------------------------------------------------------------------
    def frame_time(self, k: int) -> float:
        return k / self.frame_rate

    def line_offsets(self) -> np.ndarray:
        """``(i - (M-1)/2) * line_time`` for i in [0, M): shape (M,), seconds."""
        i = np.arange(self.num_lines, dtype=np.float64)
        return (i - (self.num_lines - 1) / 2.0) * self.line_time

    def exposure_of(self, stream: StreamSpec) -> float:
        return self.exposure_time if stream.exposure == "rs" else self.gs_exposure_time

    def window_centres(self, stream: StreamSpec, k: int) -> np.ndarray:
        """Centre time of each line's window for ``stream`` at frame k: shape (M,)."""
        tk = self.frame_time(k)
        off = self.line_offsets()
        if stream.rolling:
            return tk + off
        centre = {"frame": 0.0, "first": off[0], "last": off[-1]}[stream.centre]
        return np.full(self.num_lines, tk + centre)

    def windows(self, stream: StreamSpec, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(start, end) of each line's exposure window, shape (M,) each, seconds."""
        c = self.window_centres(stream, k)
        half = self.exposure_of(stream) / 2.0
        return c - half, c + half

    def span(self, stream: StreamSpec, k: int) -> tuple[float, float]:
        """Earliest start and latest end over all lines of ``stream`` at frame k."""
        s, e = self.windows(stream, k)
        return float(s.min()), float(e.max())

    def frames_span(self, first: int, last: int, margin: float = 0.05) -> tuple[float, float]:
        """Seconds covering every line window of frames first..last of every stream, with
        ``margin`` on both sides (what a keyframed track must span)."""
        half = self.readout_time / 2 + max(self.exposure_time, self.gs_exposure_time) / 2 + margin
        return self.frame_time(first) - half, self.frame_time(last) + half

    def check_float32_times(self, last_frame: int, where: str) -> None:
        """Refuse frames so far from t = 0 that float32 times (the render kernels') cannot
        place a line's window to a quarter of the line time (or of the GS exposure)."""
        t = abs(self.frame_time(last_frame)) + self.readout_time + self.exposure_time
        finest = min(
            v for v in (self.line_time, self.gs_exposure_time, self.exposure_time) if v > 0
        )
        spacing = float(np.spacing(np.float32(min(t, 3e38))))
        if not spacing <= finest / 4:
            raise RssimError(
                f"{where}: frame {last_frame} lies {t:.3g} s from t = 0, where float32 times are "
                f"{spacing:.2g} s apart, more than a quarter of {finest:.3g} s; render frames "
                f"nearer t = 0"
            )

    def summary(self) -> dict:
        """The resolved timing, for `rssim check` and meta.json."""
        period = self.frame_period
        rs_start, rs_end = self.span(STREAMS["rs_blur"], 0)
        return {
            "frame_rate": self.frame_rate,
            "frame_period": period,
            "exposure_time": self.exposure_time,
            "gs_exposure_time": self.gs_exposure_time,
            "line_time": self.line_time,
            "readout_time": self.readout_time,
            "num_lines": self.num_lines,
            "readout_direction": self.readout_direction,
            "rs_frame_span": rs_end - rs_start,
            # How long frame k's last line is still exposing once frame k+1's first
            # line has started (0 when the frames do not overlap).
            "overlap_with_next_frame": max(0.0, rs_end - (rs_start + period)),
        }
