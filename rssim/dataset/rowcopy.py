"""The row-copy baseline (Fastec-RS / RS-GOPRO recipe) on rssim's own renders.

For RS frame k the recipe films a high-speed global-shutter video of the same scene:
sub-frames at ``tau_j = j / fps`` (each an instantaneous GS render, `render_instant`,
with its own samples), each exposed by a colour camera with the RS camera's sensor (CFA,
demosaic, noise), a per-sub-frame exposure/gain jitter (factor ``1 + N(0, gain_jitter)``)
and independent shot and read noise.  Its aperture is opened by ``t_e * fps`` so that a
sub-frame collects the electrons of the RS camera's t_e exposure (equal brightness and
noise level).  RS line i is then copied from the ``n = max(1, round(t_e * fps))``
sub-frames nearest its centre c_i and averaged (GOPRO-style blur synthesis), in linear
values; ``average=1`` is Fastec-RS's recipe (one sub-frame per line, no blur).  Line
times are thus quantised to 1/fps, and lines taken from different sub-frames carry
different gains and noise: the striping the physical estimator avoids.  Averaging n
sub-frames divides a line-to-line gain step by n (consecutive lines share n - 1 of them).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..denoise import denoise
from ..description.timing import STREAMS
from .camera_pipeline import CameraProfile, expose

#: Sub-frame rate of the high-speed GS video (fps) and the std of its per-frame gain.
DEFAULT_FPS = 960.0
DEFAULT_GAIN_JITTER = 0.03
#: Image rows rendered around the rows a sub-frame gives (the denoiser's and demosaic's
#: context); even, so that every strip starts on the CFA's phase.
STRIP_MARGIN = 16


@dataclass
class RowCopyFrame:
    """One row-copied RS frame.

    sensor: (H, W, 3) float32 normalised sensor values v in [0, 1] (noisy, jittered;
        `camera_pipeline.response_curve` encodes them into the rolling PNG).
    radiance: (H, W, 3) float32 linear radiance the recipe assembles from the clean
        sub-frames (no jitter, no noise): the recipe's noise-free image, for the EXR and
        as the striping index's reference.
    info: the record for meta.json (fps, sub-frames per line, sub-frames, jitter).
    """

    sensor: np.ndarray
    radiance: np.ndarray
    info: dict


def rowcopy_frame(
    renderer,
    frame: int,
    spp: int,
    seed: int,
    camera: CameraProfile,
    rng: np.random.Generator,
    fps: float = DEFAULT_FPS,
    gain_jitter: float = DEFAULT_GAIN_JITTER,
    exposure_gain: float = 1.0,
    average: int | None = None,
    denoise_method: str = "none",
) -> RowCopyFrame:
    """The row copy of RS frame ``frame`` (radiance x exposure_gain -> sensor values).

    ``camera`` is the high-speed camera's sensor (each sub-frame goes through its CFA and
    demosaic, as a colour video camera's frames do); ``average`` overrides n;
    ``denoise_method`` cleans each sub-frame as the physical streams are cleaned.
    """
    timing = renderer.desc.sensor.timing
    centres = timing.window_centres(STREAMS["rs_blur"], frame)  # (M,) per line
    n = average or max(1, int(round(timing.exposure_time * fps)))  # 1: Fastec-RS (no blur)
    # the n sub-frames nearest each line centre: j0 .. j0 + n - 1
    first = np.round(centres * fps - (n - 1) / 2).astype(np.int64)
    needed = np.unique((first[:, None] + np.arange(n)[None]).ravel())
    # A colour high-speed camera: the RS camera's sensor (CFA + demosaic, noise), not misaligned.
    video = dataclasses.replace(camera, misalign_px=(0.0, 0.0), misalign_deg=0.0)
    # The high-speed camera is auto-exposed (aperture opened by t_e * fps) to the electrons,
    # hence the brightness and noise level, of the RS camera's own t_e exposure.
    scale = timing.exposure_time * fps
    h, w = renderer.shape
    line = renderer.pixel_line.reshape(h, w)
    # (J, H, W, 3) each, in the order of ``needed``
    clean: list[np.ndarray] = []
    exposed: list[np.ndarray] = []
    for j in needed:
        # only the image rows holding lines that copy from sub-frame j, with a margin: a
        # sub-frame gives about n / (t_r fps) of a top-to-bottom frame (side scans: all rows)
        uses = ((first[line] <= j) & (j < first[line] + n)).any(axis=1).nonzero()[0]
        y0 = max(0, int(uses[0]) - STRIP_MARGIN) // 2 * 2
        y1 = min(h, int(uses[-1]) + 1 + STRIP_MARGIN)
        sub = renderer.render_instant(j / fps, spp, seed, (y0, y1))
        strip = denoise(sub.image, sub.albedo, sub.normal, denoise_method, sub.variance)
        jitter = 1.0 + gain_jitter * rng.standard_normal()
        seen = expose(
            strip * (exposure_gain * jitter), video, 1.0 / fps, rng, exposure_gain=scale
        ).astype(np.float32)
        for frames, rows in ((clean, strip), (exposed, seen)):  # a camera's frame: no MC noise
            full = np.zeros((h, w, 3), np.float32)
            full[y0:y1] = rows
            frames.append(full)
    ys, xs = np.mgrid[:h, :w]
    # pixel (y, x) of line i takes its a-th sub-frame from video frame first[i] + a
    picks = [np.searchsorted(needed, first + a)[line] for a in range(n)]
    copy = [np.stack(v) for v in (exposed, clean)]
    sensor, radiance = (
        np.mean([v[p, ys, xs] for p in picks], axis=0).astype(np.float32) for v in copy
    )
    return RowCopyFrame(
        sensor,
        radiance,
        {"fps": fps, "subframes_per_line": n, "subframes": len(needed), "gain_jitter": gain_jitter},
    )
