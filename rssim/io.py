"""Writers: one per layer kind, every file written to a temp name and renamed.

* `write_exr`: linear float32 RGB (H, W, 3) -> OpenEXR, ZIP compression.
* `write_png`: linear float32 RGB (H, W, 3) -> 8-bit sRGB preview; `write_png8`: uint8 as is.
* `write_gt`: a ground-truth field -> EXR with the named channels of rssim.description.gt_kinds.
* `write_json`: sorted keys, 2-space indent, trailing newline (byte-stable).
* `check_path` (an output path must be UTF-8 and lead somewhere) and
  `remove_stale_temps` (a killed write's temp files, removed by the folder's next writer).
"""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from folderlock import check_writes

from .colour import LUMA
from .errors import RssimError
from .layout import atomic_temp_of


def cannot_write(path, error: OSError) -> RssimError:
    """The one-line error for a file or folder that cannot be written."""
    return RssimError(f"{path}: cannot write: {error.strerror or error}")


_UMASK = os.umask(0)
os.umask(_UMASK)


@contextmanager
def atomic_path(path: Path):
    """Yield a temp path beside ``path``; rename onto it only if the block succeeds."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
        )
    except OSError as e:
        raise cannot_write(path, e)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual file mode
        check_writes(path)  # a job that lost its folder's lock renames nothing onto it
        os.replace(tmp, path)
    except OSError as e:
        _remove(tmp)
        raise cannot_write(path, e)
    except BaseException:
        _remove(tmp)
        raise


def remove_stale_temps(folder: Path, names) -> None:
    """Remove, in ``folder`` (not below), the temp files that a killed `atomic_path` write
    left for any of ``names`` (file names rssim writes there).  Only for a folder whose
    writer holds it (its lock): a temp there is a dead writer's, never a live one's."""
    names = set(names)
    try:
        for p in Path(folder).iterdir() if Path(folder).is_dir() else ():
            if atomic_temp_of(p.name) in names and p.is_file() and not p.is_symlink():
                p.unlink()
    except OSError as e:
        raise cannot_write(folder, e)


def check_path(path: Path, flag: str) -> None:
    """A path rssim will write must be text (it goes into meta.json and messages) and
    lead somewhere (not round a symbolic link loop)."""
    try:
        str(path).encode("utf-8")
    except UnicodeEncodeError:
        raise RssimError(f"{flag} {ascii(str(path))}: the path is not valid UTF-8")
    try:
        Path(path).resolve()
    except (RuntimeError, OSError):
        raise RssimError(f"{flag} {path}: a symbolic link loop")


def _remove(p) -> None:
    try:
        os.unlink(p)
    except FileNotFoundError:
        pass


def write_exr(
    path: Path,
    image: np.ndarray,
    pixel_format: str = "rgb",
    half: bool = False,
    alpha: np.ndarray | None = None,
) -> None:
    """image: (H, W, 3) float32 linear RGB -> an EXR in the film's ``pixel_format``
    (rgb, rgba, luminance, luminance_alpha; alpha (H, W), 1 when not given), float32 or
    ``half`` float16 components."""
    img = np.ascontiguousarray(image, dtype=np.float32)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"write_exr wants (H, W, 3), got {img.shape}")
    dtype = np.float16 if half else np.float32
    a = np.ones(img.shape[:2], np.float32) if alpha is None else np.asarray(alpha, np.float32)
    if pixel_format == "rgb":
        layers = {"RGB": img}
    elif pixel_format == "rgba":
        layers = {"RGBA": np.concatenate([img, a[..., None]], -1)}
    else:
        y = (img.astype(np.float64) @ np.array(LUMA)).astype(np.float32)
        layers = {"Y": y, "A": a} if pixel_format == "luminance_alpha" else {"Y": y}
    _write_exr_layers(path, {k: np.ascontiguousarray(v, dtype=dtype) for k, v in layers.items()})


def _write_exr_layers(path: Path, layers: dict[str, np.ndarray]) -> None:
    """The one OpenEXR writer (ZIP, scanlines); its RuntimeErrors (a full disk, a
    vanished folder) become the one-line 'cannot write' error."""
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with atomic_path(path) as tmp:
        try:
            with OpenEXR.File(header, layers) as f:
                f.write(str(tmp))
        except RuntimeError as e:
            raise RssimError(
                f"{path}: cannot write: {str(e).splitlines()[0] if str(e) else 'OpenEXR failed'}"
            )


def write_exr_channels(path: Path, channels: dict[str, np.ndarray]) -> None:
    """Named single-channel layers, each (H, W): float32 -> FLOAT, uint -> UINT (32 bit)."""
    data = {}
    for name, a in channels.items():
        a = np.asarray(a)
        data[name] = np.ascontiguousarray(a, dtype=np.uint32 if a.dtype.kind == "u" else np.float32)
    _write_exr_layers(path, data)


def read_exr_channels(path: Path) -> dict[str, np.ndarray]:
    """Every channel of an EXR as (H, W) arrays (RGB layers come back as (H, W, 3))."""
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as f:
        return {name: np.array(ch.pixels) for name, ch in f.channels().items()}


def write_gt(path: Path, kind: str, field: np.ndarray) -> None:
    """One ground-truth field (see rssim.description.gt_kinds for shapes) -> EXR with its named channels."""
    from .description.gt_kinds import GT_CHANNELS

    names = GT_CHANNELS[kind]
    field = field[..., None] if field.ndim == 2 else field
    write_exr_channels(path, {n: field[..., c] for c, n in enumerate(names)})


def read_gt(path: Path, kind: str) -> np.ndarray:
    """Inverse of `write_gt`: (H, W) or (H, W, C) array."""
    from .description.gt_kinds import GT_CHANNELS

    ch = read_exr_channels(path)
    names = GT_CHANNELS[kind]
    if kind == "object_id":
        return ch["id"].astype(np.uint16)
    a = np.stack([ch[n] for n in names], -1).astype(np.float32)
    return a[..., 0] if len(names) == 1 else a


def read_exr(path: Path) -> np.ndarray:
    """(H, W, 3) float32 from an EXR written by `write_exr` (luminance files as grey)."""
    import OpenEXR

    try:
        with OpenEXR.File(str(path)) as f:
            channels = f.channels()
            if "RGB" in channels or "RGBA" in channels:
                return np.array(channels.get("RGB", channels.get("RGBA")).pixels, dtype=np.float32)[
                    ..., :3
                ]
            y = np.array(channels["Y"].pixels, dtype=np.float32)
            return np.repeat(y[..., None], 3, -1)
    except (RuntimeError, KeyError) as e:
        raise RssimError(
            f"{path}: not a readable RGB EXR ({str(e).splitlines()[0] if str(e) else type(e).__name__})"
        )


def read_png(path: Path) -> np.ndarray:
    """(H, W, C) array of a PNG (uint8, or uint16 for 16-bit files); one-line errors."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            return np.asarray(im)
    except Image.DecompressionBombError as e:  # PIL's guard: ~179 M pixels and up
        raise RssimError(f"{path}: too large to read safely ({e})")
    except (OSError, ValueError) as e:
        raise RssimError(f"{path}: not a readable image ({e})")


def read_json(path: Path, what: str = "JSON file") -> dict:
    """A JSON object from ``path``; a missing, truncated or non-object file is one line."""
    try:
        data = json.loads(Path(path).read_text())
    except OSError as e:
        raise RssimError(f"{path}: cannot read {what}: {e.strerror or e}")
    except ValueError as e:
        raise RssimError(f"{path}: not a valid {what} ({e})")
    if not isinstance(data, dict):
        raise RssimError(f"{path}: not a valid {what} (not a JSON object)")
    return data


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear [0, 1] -> sRGB-encoded [0, 1] (IEC 61966-2-1), clipped."""
    x = np.clip(np.nan_to_num(linear, nan=0.0), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def to_uint8(encoded: np.ndarray) -> np.ndarray:
    return np.round(np.clip(encoded, 0, 1) * 255.0).astype(np.uint8)


def write_png(path: Path, image: np.ndarray) -> None:
    """image: (H, W, 3) float32 linear RGB -> 8-bit sRGB PNG."""
    write_png8(path, to_uint8(srgb_encode(image)))


def write_png8(path: Path, pixels: np.ndarray, compress_level: int = 6) -> None:
    """pixels: (H, W, 3) uint8, already encoded (camera pipeline, textures) -> PNG."""
    from PIL import Image

    with atomic_path(path) as tmp:
        Image.fromarray(pixels).save(tmp, format="PNG", compress_level=compress_level)


def write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path: Path, data: dict) -> None:
    """``data`` as JSON (a NaN or infinity, which JSON cannot hold, is written null)."""
    text = json.dumps(_finite(data), indent=2, sort_keys=True, default=_jsonable, allow_nan=False)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n")


def _finite(x):
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, np.ndarray):
        return _finite(x.tolist())
    if isinstance(x, (float, np.floating)) and not np.isfinite(x):
        return None
    return x


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x)}")
