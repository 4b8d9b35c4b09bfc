"""Mitsuba backend: plugins, renderer, ground truth.  Import its modules only after a
variant is set (`rssim.variant.select_variant` sets it and registers the plugins)."""


def register_plugins() -> None:
    """Register rssim's Mitsuba plugins (``rolling_shutter`` sensor, ``flicker`` texture)
    with the current variant; `rssim.variant.select_variant` calls it once."""
    from . import flicker_texture, rolling_shutter

    rolling_shutter.register()
    flicker_texture.register()
