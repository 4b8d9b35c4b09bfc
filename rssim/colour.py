"""Colour facts shared by every layer (plain numpy)."""

from __future__ import annotations

#: Luminance Y of linear Rec. 709 / sRGB RGB: the Y row of the RGB -> XYZ matrix, the
#: weights Mitsuba's luminance films and ``mi.luminance`` use
LUMA = (0.212671, 0.715160, 0.072169)
