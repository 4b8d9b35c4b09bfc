"""Ground-truth kinds of docs/conventions.md and their EXR channels (no drjit here).

| kind | array | EXR channels |
|---|---|---|
| depth | (H, W) float32, metres along the optical axis, inf for sky | Z |
| rs_to_gs | (H, W, 2) float32 px: RS pixel p + d is the same point in the GS image | dx, dy |
| flow_fwd / flow_bwd | (H, W, 2) float32 px, GS frame k -> k+1 / k-1 | dx, dy |
| line_time | (H, W) float32 s, c_i - t_k of the RS image | T |
| object_id | (H, W) uint16, 0 = background/static, i = i-th moving object (meta.json) | id (UINT) |
"""

from __future__ import annotations

from ..errors import RssimError

GT_CHANNELS: dict[str, tuple[str, ...]] = {
    "depth": ("Z",),
    "rs_to_gs": ("dx", "dy"),
    "flow_fwd": ("dx", "dy"),
    "flow_bwd": ("dx", "dy"),
    "line_time": ("T",),
    "object_id": ("id",),
}
GT_KINDS = tuple(GT_CHANNELS)


def parse_gt_kinds(text: str) -> tuple[str, ...]:
    """``depth,rs_to_gs`` or ``all`` -> kinds in GT_KINDS order, validated."""
    if text.strip() == "all":
        return GT_KINDS
    kinds = [k.strip() for k in text.split(",") if k.strip()]
    if not kinds:
        raise RssimError("--gt needs at least one kind")
    for k in kinds:
        if k not in GT_CHANNELS:
            raise RssimError(
                f"unknown ground-truth kind {k!r} (expected {', '.join(GT_KINDS)} or all)"
            )
    return tuple(k for k in GT_KINDS if k in kinds)
