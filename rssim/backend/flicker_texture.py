"""The ``flicker`` Mitsuba texture plugin (import after the variant is set; `register()`)."""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi

from ..description.flicker import flicker_factor


class FlickerTexture(mi.Texture):
    r"""A nested texture modulated in time like a lamp on AC mains:
    ``value(si) = nested(si) * (1 + depth * cos(2 pi frequency si.time + phase))``.

    Put it as the ``radiance`` of an ``area`` emitter (or any texture slot): every path
    that reaches the lamp at time t carries the factor of t, so rolling-shutter lines,
    whose windows are shifted by the line time, show mains banding with the closed form of
    `rssim.description.flicker.window_mean`, and a global shutter one uniform factor.  The factor's
    time mean is 1: the lamp's average radiance is the nested texture's.

    .. list-table::
       :header-rows: 1

       * - Parameter
         - Type
         - Unit
         - Default
         - Description
       * - texture
         - texture or rgb
         - radiance
         - 1.0
         - The lamp's mean radiance (nested texture, e.g. ``bitmap`` or ``rgb``).
       * - frequency
         - float
         - Hz
         - 100
         - Light flicker frequency: twice the mains (100 on 50 Hz, 120 on 60 Hz).
       * - depth
         - float
         - --
         - 1.0
         - Modulation depth in [0, 1] (0: steady light).
       * - phase
         - float
         - degrees
         - 0
         - Phase of the modulation at t = 0.

    Example::

        <emitter type="area">
          <texture type="flicker" name="radiance">
            <float name="frequency" value="100"/> <float name="depth" value="0.6"/>
            <rgb name="texture" value="2.0"/>
          </texture>
        </emitter>
    """

    def __init__(self, props: mi.Properties):
        mi.Texture.__init__(self, props)
        self.nested = props.get_emissive_texture("texture", 1.0)
        self.frequency = float(props.get("frequency", 100.0))
        self.depth = float(props.get("depth", 1.0))
        self.phase_deg = float(props.get("phase", 0.0))
        if not (self.frequency >= 0 and math.isfinite(self.frequency)):
            raise ValueError(f"flicker: frequency must be >= 0 Hz, got {self.frequency}")
        if not 0.0 <= self.depth <= 1.0:
            raise ValueError(f"flicker: depth must be in [0, 1], got {self.depth}")

    def factor(self, time: mi.Float) -> mi.Float:
        return flicker_factor(time, self.frequency, self.depth, self.phase_deg, cos=dr.cos)

    def eval(self, si, active=True):
        return self.nested.eval(si, active) * self.factor(si.time)

    def eval_1(self, si, active=True):
        return self.nested.eval_1(si, active) * self.factor(si.time)

    def mean(self):
        return self.nested.mean()

    def is_spatially_varying(self):
        return self.nested.is_spatially_varying()

    def to_string(self):
        return f"FlickerTexture[frequency={self.frequency:g}, depth={self.depth:g}]"


def register() -> None:
    """Register ``flicker`` with Mitsuba (call after the variant is set)."""
    mi.register_texture("flicker", lambda props: FlickerTexture(props))
