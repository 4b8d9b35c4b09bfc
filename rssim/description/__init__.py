"""The description layer: what a scene, a sensor and a shutter are, in plain Python and
numpy (no drjit, no Mitsuba: a test enforces it), so timing maths and scene validation
run without a renderer.  The backend turns these descriptions into renders."""
