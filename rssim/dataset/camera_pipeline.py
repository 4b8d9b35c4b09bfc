"""Camera pipeline: linear render -> 8-bit PNG through a physically based sensor model.

For a pixel of linear radiance L (the EXR value) and a camera of exposure t (s):

    mean electrons    e  = L * exposure_gain / gain * t * transmission * quantum_scale
    shot noise        e' ~ Poisson(e)                      (per photosite)
    read noise        e'' = e' + N(0, read_noise^2)         (electrons)
    full well         v  = clip(e'' * gain / full_well, 0, 1)
    CFA (optional)    keep one colour per photosite (``cfa``), demosaic (colour-demosaicing)
    ISP colour        v' = Y + saturation (v - Y), Y the pixel's luminance
    response          y  = CRF(v')  (``response``: srgb, gamma, filmic)
    quantisation      round(255 y)

``gain`` is the analog gain (ISO): auto-exposure (``exposure_gain``) lowers the light by
the same factor, so a higher gain means fewer electrons and more relative noise.
Defaults mimic the BS-RSCD rig: a 50/50 beam splitter (transmission 0.5 for both
cameras) and an ND filter of t_gs / t_e on the RS camera (1/8 for 16 ms and 2 ms; for a
shorter RS exposure the factor is above 1: the common iris opens and the GS camera's ND
takes it back), so both record equal intensities; radiance 1 fills the full well.  The sensor has
``binning`` x ``binning`` photosites per output pixel and the frame is averaged down to
the output size, as BS-RSCD's 1280x920 frames were downsampled 2x: noise halves and
demosaicing artifacts vanish (with the 2x2 Bayer pattern at output resolution, Malvar's
demosaic alone measured 1.3 grey levels on a noiseless street).  The photosites' full
well (15 ke-) and the gain range [1, 1.8] give daylight frames the noise of real footage
(about one grey level on `metrics.noise_sigma`, Immerkaer's estimator) and a static
RS/GS pair 37-40 dB apart (tests/test_denoise.py; 4 ke- at output resolution and gains
up to 4 gave 2-4 levels, seven times real footage).  The GS camera may be
misaligned by a sub-pixel homography residual (``misalign_px`` shift, ``misalign_deg``
rotation about the image centre), applied to its linear image before noise.

Parameters of `CameraProfile` (one per camera):

| name | type | unit | default |
|---|---|---|---|
| full_well | float | electrons (per photosite) | 15000 |
| quantum_scale | float | e- per (radiance * s) | 1.5e7 |
| transmission | float | - | 0.5 (GS), 0.5 t_gs / t_e (RS: 0.0625 at 2 ms / 16 ms) |
| read_noise | float | electrons (std) | 3 |
| shot_noise | bool | - | true |
| gain | float | - | 1 |
| cfa | str | none, RGGB, BGGR, GRBG, GBRG | RGGB |
| demosaic | str | malvar2004, menon2007, bilinear | malvar2004 |
| response | str | srgb, gamma, filmic | filmic |
| gamma | float | - | 2.2 |
| misalign_px | (float, float) | px (dx, dy) | (0, 0) |
| misalign_deg | float | degrees | 0 |
| psf_px | float | px (Gaussian sigma) | 0 |
| binning | int | photosites per pixel side | 2 |
| saturation | float | - | 0.68 (the ISP's colour: 0 grey, 1 as rendered) |

`[camera]` in the generate config: ``rs = {...}`` and ``gs = {...}`` override fields;
``auto_exposure = 0.47`` is the rig's metering: the first GS frame's 99th-percentile
luminance lands at that fraction of full well (`auto_exposure`; above 1 the brightest
percent clips, as a camera metering for mid-tones does).  The metering and the
saturation are fitted to real street footage's brightness and colourfulness (`rssim
calibrate --fit`, docs/calibration.md: 0.8 and 1 read 146 grey levels and 34.5 where six
Fastec-RS pairs read 105 and 20.7);
``random = {gain = [1, 1.8], read_noise = [2, 6], gamma = [2.0, 2.4], misalign_px = [0, 0.25],
misalign_deg = [0, 0.05], psf_px = [0.4, 0.8]}`` are ranges drawn per sequence
(misalign_px is the shift's length, in a random direction).  ``psf_px`` is the lens's
blur (with the sensor's optical low-pass filter): a Gaussian point-spread function of
that sigma on the linear image, one draw for both cameras of the rig.  Real frames are
that soft: without it, rendered edges and textures alone measured 2 grey levels on the
noise estimator, twice real footage's total.  The range is in pixels of a frame
`PSF_REFERENCE_WIDTH` (640) px wide, the size it was matched at; a frame of another width
gets the same lens, sigma x width / 640 of its own pixels, so a native 320x240 render
keeps the fine detail of a 640x480 one measured at 320 px (spectrum slope -2.72 against
-2.73; in its own pixels the blur read -3.18, benchmarks/HISTORY.md).  ``noiseless()``
of a default profile (no noise, no CFA, sRGB) reproduces plain sRGB encoding.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from strictconf import ConfigError, build

from ..colour import LUMA
from ..description.timing import DEFAULT_EXPOSURE_TIME, DEFAULT_GS_EXPOSURE_TIME
from ..errors import RssimError
from ..io import srgb_encode, to_uint8

CFA_PATTERNS = ("none", "RGGB", "BGGR", "GRBG", "GBRG")
DEMOSAIC = ("malvar2004", "menon2007", "bilinear")
RESPONSES = ("srgb", "gamma", "filmic")
RANDOM_KEYS = ("gain", "read_noise", "gamma", "misalign_px", "misalign_deg", "psf_px")
#: the frame width (px) the ``psf_px`` range is in: the lens blur is an angle, the same at
#: every render size (640: the real footage it was matched to)
PSF_REFERENCE_WIDTH = 640


@dataclass(frozen=True)
class CameraProfile:
    full_well: float = 15000.0
    quantum_scale: float = 1.5e7
    transmission: float = 0.5
    read_noise: float = 3.0
    shot_noise: bool = True
    gain: float = 1.0
    cfa: str = "RGGB"
    demosaic: str = "malvar2004"
    response: str = "filmic"
    gamma: float = 2.2
    misalign_px: tuple[float, float] = (0.0, 0.0)
    misalign_deg: float = 0.0
    psf_px: float = 0.0
    binning: int = 2
    #: fitted with the metering target (`AUTO_EXPOSURE_TARGET`) by `rssim calibrate`'s
    #: tone stage to real Fastec-RS pairs (docs/calibration.md)
    saturation: float = 0.68

    def noiseless(self) -> CameraProfile:
        """The same camera without noise, CFA, lens blur, misalignment or ISP colour and with
        the sRGB curve: for the default profiles (radiance 1 fills the full well) this is
        plain sRGB encoding."""
        return dataclasses.replace(
            self,
            read_noise=0.0,
            shot_noise=False,
            cfa="none",
            response="srgb",
            saturation=1.0,
            misalign_px=(0.0, 0.0),
            misalign_deg=0.0,
            psf_px=0.0,
        )

    def without_noise(self) -> CameraProfile:
        """The same camera without shot and read noise (CFA, demosaic, response curve and
        misalignment kept): what it would deliver of the same scene with no noise at all."""
        return dataclasses.replace(self, read_noise=0.0, shot_noise=False)

    def validate(self, where: str = "camera") -> CameraProfile:
        for name in ("full_well", "quantum_scale", "transmission", "gain", "gamma"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v > 0 and math.isfinite(v)):
                raise RssimError(f"{where}: {name} must be positive, got {v!r}")
        if not (isinstance(self.read_noise, (int, float)) and self.read_noise >= 0):
            raise RssimError(f"{where}: read_noise must be >= 0, got {self.read_noise!r}")
        if self.cfa not in CFA_PATTERNS:
            raise RssimError(
                f"{where}: unknown cfa {self.cfa!r} (expected {', '.join(CFA_PATTERNS)})"
            )
        if self.demosaic not in DEMOSAIC:
            raise RssimError(
                f"{where}: unknown demosaic {self.demosaic!r} (expected {', '.join(DEMOSAIC)})"
            )
        if self.response not in RESPONSES:
            raise RssimError(
                f"{where}: unknown response {self.response!r} (expected {', '.join(RESPONSES)})"
            )
        if not (isinstance(self.binning, int) and 1 <= self.binning <= 4):
            raise RssimError(f"{where}: binning must be an integer in [1, 4], got {self.binning!r}")
        if not (isinstance(self.saturation, (int, float)) and 0 <= self.saturation <= 2):
            raise RssimError(f"{where}: saturation must be in [0, 2], got {self.saturation!r}")
        if not (isinstance(self.psf_px, (int, float)) and 0 <= self.psf_px <= 5):
            raise RssimError(f"{where}: psf_px must be in [0, 5] px, got {self.psf_px!r}")
        if (
            len(self.misalign_px) != 2
            or math.hypot(*self.misalign_px) >= 1
            or abs(self.misalign_deg) > 1
        ):
            raise RssimError(
                f"{where}: misalignment must stay under 1 px (misalign_px {list(self.misalign_px)}, "
                f"misalign_deg {self.misalign_deg})"
            )
        return self

    def electrons_per_unit(self, exposure: float, exposure_gain: float = 1.0) -> float:
        """Mean electrons for radiance 1 over ``exposure`` seconds."""
        return exposure_gain / self.gain * exposure * self.transmission * self.quantum_scale


def default_profiles(
    rs_exposure: float = DEFAULT_EXPOSURE_TIME, gs_exposure: float = DEFAULT_GS_EXPOSURE_TIME
) -> dict[str, CameraProfile]:
    """BS-RSCD-like pair behind a 50/50 splitter, filters equalising intensities: the RS
    camera collects gs_exposure / rs_exposure of its light (an ND of 1/8 for BS-RSCD's 16 ms
    and 2 ms; for a shorter RS exposure the rig's common iris opens by the ratio and an ND
    on the GS camera takes it back), so both record what the GS camera alone would."""
    nd = gs_exposure / rs_exposure if rs_exposure > 0 else 1.0
    return {"rs": CameraProfile(transmission=0.5 * nd), "gs": CameraProfile(transmission=0.5)}


def _profile(base: CameraProfile, overrides: dict, where: str) -> CameraProfile:
    if not isinstance(overrides, dict):
        raise RssimError(f"{where} must be a table, got {overrides!r}")
    names = {f.name for f in dataclasses.fields(CameraProfile)}
    for k in overrides:
        if k not in names:
            raise RssimError(
                f"{where}: unknown key {k!r} (expected one of {', '.join(sorted(names))})"
            )
    try:  # each value typed as its field (a string is no bool, true no integer)
        typed = build(CameraProfile, {**dataclasses.asdict(base), **overrides}, where)
    except ConfigError as e:
        raise RssimError(str(e)) from None
    return typed.validate(where)


def profile_from_record(record: dict, where: str) -> CameraProfile:
    """A meta.json ``generator.camera_pipeline`` entry -> CameraProfile (validated); records
    written before the ISP's saturation existed (version 0.5.3 and older) had none: 1."""
    return _profile(CameraProfile(), {"saturation": 1.0, **record}, where)


def camera_profiles(
    section: dict,
    exposures: tuple[float, float] = (DEFAULT_EXPOSURE_TIME, DEFAULT_GS_EXPOSURE_TIME),
) -> tuple[dict[str, CameraProfile], dict[str, tuple[float, float]]]:
    """The ``[camera]`` config section -> ({"rs", "gs"} profiles, random ranges), validated;
    ``exposures`` (RS t_e, GS t_gs in s) set the default ND filter (`default_profiles`)."""
    section = dict(section or {})
    unknown = set(section) - {"rs", "gs", "random", "auto_exposure"}
    if unknown:
        raise RssimError(
            f"config [camera]: unknown key {sorted(unknown)[0]!r} "
            f"(expected rs, gs, random, auto_exposure)"
        )
    exposure_target(section)
    base = default_profiles(*exposures)
    profiles = {
        c: _profile(base[c], section.get(c, {}), f"config [camera.{c}]") for c in ("rs", "gs")
    }
    ranges = {
        "gain": (1.0, 1.8),
        "read_noise": (2.0, 6.0),
        "gamma": (2.0, 2.4),
        "misalign_px": (0.0, 0.25),
        "misalign_deg": (0.0, 0.05),
        "psf_px": (0.4, 0.8),
    }
    random = section.get("random", {})
    if not isinstance(random, dict):
        raise RssimError(f"config [camera] random must be a table, got {random!r}"[:200])
    for k, v in random.items():
        if k not in RANDOM_KEYS:
            raise RssimError(
                f"config [camera.random]: unknown key {k!r} (expected {', '.join(RANDOM_KEYS)})"
            )
        numbers = isinstance(v, (list, tuple)) and len(v) == 2
        numbers = numbers and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v
        )
        if not (numbers and 0 <= v[0] <= v[1]):
            raise RssimError(
                f"config [camera.random] {k} must be [low, high] with 0 <= low <= high, got {v!r}"[
                    :200
                ]
            )
        ranges[k] = (float(v[0]), float(v[1]))
    if ranges["misalign_px"][1] >= 1:
        raise RssimError("config [camera.random] misalign_px must stay under 1 px")
    for end in (0, 1):  # every camera a range can draw must be valid: checked before rendering
        values: dict = {k: r[end] for k, r in ranges.items()}
        values["misalign_px"] = (values["misalign_px"], 0.0)
        for cam in ("rs", "gs"):
            where = f"config [camera.random] ({'low' if end == 0 else 'high'} ends)"
            dataclasses.replace(profiles[cam], **values).validate(where)
    return profiles, ranges


def draw_profiles(
    section: dict,
    rng: np.random.Generator,
    exposures: tuple[float, float] = (DEFAULT_EXPOSURE_TIME, DEFAULT_GS_EXPOSURE_TIME),
    width: int = PSF_REFERENCE_WIDTH,
) -> dict[str, CameraProfile]:
    """Per-sequence profiles: the configured ones with the random ranges drawn, for frames
    ``width`` px wide.

    Gain and read noise are drawn per camera; gamma and the lens blur are shared (one
    response family, one lens design per rig); the misalignment applies to the GS camera
    only.  The blur is drawn last, so the other draws are those of earlier versions, and
    drawn at `PSF_REFERENCE_WIDTH`: the profiles' ``psf_px`` is in pixels of ``width``.
    """
    profiles, ranges = camera_profiles(section, exposures)
    u = lambda k: float(rng.uniform(*ranges[k]))  # noqa: E731
    gamma = u("gamma")
    out = {}
    for cam in ("rs", "gs"):
        out[cam] = dataclasses.replace(
            profiles[cam], gain=u("gain"), read_noise=u("read_noise"), gamma=gamma
        )
    angle = rng.uniform(0, 2 * np.pi)
    shift = u("misalign_px")
    out["gs"] = dataclasses.replace(
        out["gs"],
        misalign_px=(shift * math.cos(angle), shift * math.sin(angle)),
        misalign_deg=u("misalign_deg") * float(rng.choice([-1, 1])),
    )
    psf = u("psf_px") * width / PSF_REFERENCE_WIDTH
    out = {c: dataclasses.replace(p, psf_px=psf) for c, p in out.items()}
    return {c: p.validate(f"camera {c}") for c, p in out.items()}


# --------------------------------------------------------------------------- stages
def response_curve(v: np.ndarray, profile: CameraProfile) -> np.ndarray:
    """Camera response: normalised exposure v in [0, 1] -> encoded value in [0, 1]."""
    v = np.clip(v, 0.0, 1.0)
    if profile.response == "srgb":
        return srgb_encode(v)
    if profile.response == "gamma":
        return v ** (1.0 / profile.gamma)
    # filmic: Hable's curve (toe and shoulder), white point at v = 1, then display gamma
    a, b, c, d, e, f = 0.22, 0.30, 0.10, 0.20, 0.01, 0.30

    def hable(x):
        return (x * (a * x + c * b) + d * e) / (x * (a * x + b) + d * f) - e / f

    scale = 4.0  # v = 1 maps to the curve's linear input 4 (its shoulder)
    return np.clip(hable(v * scale) / hable(scale), 0, 1) ** (1.0 / profile.gamma)


def lens_blur(image: np.ndarray, profile: CameraProfile) -> np.ndarray:
    """(H, W, C) linear image through the lens's Gaussian PSF of sigma ``psf_px`` pixels."""
    if profile.psf_px <= 0:
        return image
    from scipy.ndimage import gaussian_filter

    return gaussian_filter(image, sigma=(profile.psf_px, profile.psf_px, 0), mode="nearest")


def misalign(image: np.ndarray, profile: CameraProfile) -> np.ndarray:
    """Warp (H, W, C) by the sub-pixel rigid residual of ``profile`` (bilinear, edge-clamped)."""
    dx, dy = profile.misalign_px
    if dx == 0 and dy == 0 and profile.misalign_deg == 0:
        return image
    from scipy.ndimage import affine_transform

    h, w = image.shape[:2]
    a = math.radians(profile.misalign_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])  # in (row, col)
    centre = np.array([(h - 1) / 2, (w - 1) / 2])
    # output(p) = input(R^-1 (p - c - s) + c): content moves by +s and rotates by a
    inv = rot.T
    offset = centre - inv @ (centre + np.array([dy, dx]))
    return np.stack(
        [
            affine_transform(image[..., ch], inv, offset=offset, order=1, mode="nearest")
            for ch in range(image.shape[2])
        ],
        -1,
    )


def _demosaic(raw: np.ndarray, profile: CameraProfile) -> np.ndarray:
    import colour_demosaicing as cd

    fn = {
        "malvar2004": cd.demosaicing_CFA_Bayer_Malvar2004,
        "menon2007": cd.demosaicing_CFA_Bayer_Menon2007,
        "bilinear": cd.demosaicing_CFA_Bayer_bilinear,
    }[profile.demosaic]
    return np.asarray(fn(raw, profile.cfa), dtype=np.float64)


def cfa_mask(h: int, w: int, pattern: str) -> np.ndarray:
    """(H, W, 3) bool: which colour each photosite records."""
    m = np.zeros((h, w, 3), dtype=bool)
    idx = {"R": 0, "G": 1, "B": 2}
    for k, (dy, dx) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
        m[dy::2, dx::2, idx[pattern[k]]] = True
    return m


def expose(
    linear: np.ndarray,
    profile: CameraProfile,
    exposure: float,
    rng: np.random.Generator,
    exposure_gain: float = 1.0,
) -> np.ndarray:
    """Linear (H, W, 3) radiance -> normalised sensor values v (H, W, 3) float64 in [0, 1]
    (before the response curve): lens blur, misalignment, electrons, noise, full well,
    CFA + demosaic on ``binning`` x ``binning`` photosites per pixel, averaged back, and
    the ISP's ``saturation``."""
    img = misalign(lens_blur(np.asarray(linear, dtype=np.float64), profile), profile)
    b = profile.binning
    if b > 1:  # each photosite of a pixel sees the pixel's (area-averaged) radiance
        img = np.repeat(np.repeat(img, b, 0), b, 1)
    e = np.clip(img, 0, None) * profile.electrons_per_unit(exposure, exposure_gain)
    if profile.cfa != "none":
        mask = cfa_mask(e.shape[0], e.shape[1], profile.cfa)
        e = np.where(mask, e, 0.0).sum(-1)  # one value per photosite
    if profile.shot_noise:
        e = rng.poisson(e).astype(np.float64)
    if profile.read_noise > 0:
        e = e + rng.normal(0.0, profile.read_noise, e.shape)
    v = np.clip(e * profile.gain / profile.full_well, 0.0, 1.0)
    if profile.cfa != "none":
        v = np.clip(_demosaic(v, profile), 0.0, 1.0)
    if b > 1:  # the frame downsampled to the output size (BS-RSCD: 1280x920 -> 640x460)
        h, w = v.shape[0] // b, v.shape[1] // b
        v = v.reshape(h, b, w, b, -1).mean((1, 3))
        v = v[..., 0] if np.ndim(linear) == 2 else v
    if profile.saturation != 1.0 and v.ndim == 3:  # the ISP's colour, about each pixel's luminance
        y = (v @ LUMA)[..., None]
        v = np.clip(y + profile.saturation * (v - y), 0.0, 1.0)
    return v


def develop(
    linear: np.ndarray,
    profile: CameraProfile,
    exposure: float,
    rng: np.random.Generator,
    exposure_gain: float = 1.0,
) -> np.ndarray:
    """The full pipeline: linear (H, W, 3) -> uint8 (H, W, 3)."""
    return to_uint8(response_curve(expose(linear, profile, exposure, rng, exposure_gain), profile))


#: the default metering: the 99th-percentile luminance at this fraction of full well
#: (fitted with the profiles' saturation; 0.8 before, which read 40 grey levels bright)
AUTO_EXPOSURE_TARGET = 0.47


def exposure_target(section: dict | None) -> float:
    """The ``[camera] auto_exposure`` target of a config section (validated)."""
    v = (section or {}).get("auto_exposure", AUTO_EXPOSURE_TARGET)
    if isinstance(v, bool) or not (isinstance(v, (int, float)) and 0 < v <= 4):
        raise RssimError(f"config [camera] auto_exposure must be in (0, 4], got {v!r}")
    return float(v)


def auto_exposure(
    linear: np.ndarray, target: float = AUTO_EXPOSURE_TARGET, percentile: float = 99.0
) -> float:
    """Scene-level exposure factor mapping the ``percentile`` luminance to ``target`` of full
    well (an iris/ND common to both cameras of the rig, as a rig operator would set)."""
    lum = np.asarray(linear, dtype=np.float64) @ np.array(LUMA)
    level = float(np.percentile(lum, percentile))
    return target / level if level > 1e-8 else 1.0
