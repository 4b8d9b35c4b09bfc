"""rssim: physically based rolling-shutter and motion-blur rendering with Mitsuba 3.

The description layer (`rssim.timing`, `rssim.camera`, `rssim.motion`, `rssim.scene`)
is plain Python and numpy; it imports no drjit, so the timing maths can be tested alone.
`rssim.backend` turns descriptions into Mitsuba renders; the variant is chosen once, in
`rssim.variant.select_variant`, by the entry point.
"""
__version__ = "0.1.0"
