"""The light of a procedural street (no drjit): day (sun + sky, or overcast) from the
street's main random stream, night (a dim sky, lamp heads on AC mains that flicker) and
image-based skies (the configured HDRIs) from streams of their own.  `light` returns the
environment emitter's XML, appends the lamps to the street's shapes and records what it
drew in the summary."""

from __future__ import annotations

import math

import numpy as np

from .snippets import diffuse, draw, pose, rgb, rot_x, shape, static


def light(street) -> str:
    """Day light from the main stream (always drawn, so it stays aligned); at night
    (own stream) a dim sky and the street lamps as flickering area lights instead."""
    day = _daylight(street)
    li = street.cfg.lighting
    rng = street.stream(0x416E7)
    if not (li.night_probability > 0 and rng.random() < li.night_probability):
        return _image_sky(street) or day
    mains = float(rng.choice(li.mains_frequency))
    depth, level, phase0 = (
        draw(rng, li.flicker_depth),
        draw(rng, li.lamp_radiance),
        rng.uniform(0, 360),
    )
    warm = np.array([1.0, 0.78, 0.5])  # sodium-ish white
    for centre in street.lamps:
        phase = phase0 + 120.0 * int(rng.integers(0, 3))  # lamps on the three phases of the grid
        light = (
            f'<emitter type="area"><texture type="flicker" name="radiance">'
            f'<float name="frequency" value="{2 * mains:g}"/><float name="depth" value="{depth:.3f}"/>'
            f'<float name="phase" value="{phase % 360:.2f}"/><rgb name="texture" value="{rgb(level * warm)}"/>'
            f"</texture></emitter>"
        )
        # a rectangle facing down (+z normal turned to -y) under the lamp arm
        street.shapes.append(
            shape(
                "rectangle",
                static(pose(rot_x(np.pi / 2), centre, [0.35, 0.12, 1])),
                diffuse([0.0, 0.0, 0.0]) + light,
            )
        )
    sky = 0.0004  # a night sky: lamp-lit ground is ~10x brighter
    street.summary["lighting"] = {
        "kind": "night",
        "sky_radiance": sky,
        "lamps": len(street.lamps),
        "mains_hz": mains,
        "flicker_hz": 2 * mains,
        "flicker_depth": round(depth, 3),
        "lamp_radiance": round(level, 3),
    }
    night = rgb(sky * np.array([0.6, 0.7, 1.0]))
    return f'  <emitter type="constant"><rgb name="radiance" value="{night}"/></emitter>'


def _image_sky(street) -> str | None:
    """With probability ``hdri_probability`` (a stream of its own), one of the configured
    HDRI skies instead of the drawn daylight: copied into assets/, turned about the
    vertical (+y) by a random angle and scaled; None otherwise."""
    li = street.cfg.lighting
    rng = street.stream(0x4D8121)
    if not (li.hdri_probability > 0 and rng.random() < li.hdri_probability):
        return None
    files = li.hdris()
    src = files[int(rng.integers(len(files)))]
    angle, scale = rng.uniform(0.0, 360.0), draw(rng, li.hdri_scale)
    name = street.texture(f"sky{src.suffix.lower()}", src.read_bytes(), src.name, "as supplied")
    street.summary["lighting"] = {
        "kind": "hdri",
        "file": src.name,
        "rotation_deg": round(angle, 3),
        "scale": round(scale, 3),
    }
    return (
        f'  <emitter type="envmap"><string name="filename" value="assets/{name}"/>'
        f'<float name="scale" value="{scale:.4f}"/><transform name="to_world">'
        f'<rotate y="1" angle="{angle:.3f}"/></transform></emitter>'
    )


def _daylight(street) -> str:
    rng, li = street.rng, street.cfg.lighting
    if rng.random() < li.overcast_probability:
        level = rng.uniform(0.8, 1.4)
        street.summary["lighting"] = {"kind": "overcast", "radiance": round(level, 3)}
        grey = rgb(level * np.array([0.95, 0.97, 1.0]))
        return f'  <emitter type="constant"><rgb name="radiance" value="{grey}"/></emitter>'
    el, az = (
        math.radians(draw(rng, li.sun_elevation)),
        math.radians(rng.uniform(-85, 85)),
    )  # Mitsuba 3.9 sunsky: z > 0 only
    turb = draw(rng, li.turbidity)
    d = [math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)]
    street.summary["lighting"] = {
        "kind": "sunsky",
        "sun_elevation_deg": round(math.degrees(el), 3),
        "sun_azimuth_deg": round(math.degrees(az), 3),
        "turbidity": round(turb, 3),
    }
    return (
        f'  <emitter type="sunsky"><vector name="sun_direction" x="{d[0]:.5f}" y="{d[1]:.5f}" z="{d[2]:.5f}"/>'
        f'<float name="turbidity" value="{turb:.3f}"/><float name="sun_scale" value="4"/>'
        f'<float name="sky_scale" value="5"/></emitter>'
    )
