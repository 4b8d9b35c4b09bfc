"""rssim: physically based rolling-shutter and motion-blur rendering with Mitsuba 3.

Layers, lowest first; each may import only the layers before it (tests/test_house.py
checks the import graph):

* `rssim.errors` (one-line errors, warnings) and `rssim.layout` (every output path);
* `rssim.description` -- plain Python + numpy, no drjit: timing, camera, motion, the
  scene XML reader, the sensor's parameter schema, ground-truth kinds, flicker maths;
* `rssim.io` -- one writer (and reader) per file kind;
* `rssim.variant` (the Mitsuba variant, set once per process) and `rssim.backend` --
  Mitsuba: the ``rolling_shutter`` sensor and ``flicker`` texture plugins, the renderer,
  object motion, ground truth;
* `rssim.render_job` -- ``rssim render``: a scene into a render folder;
* `rssim.dataset` -- datasets: planning, procedural streets, the camera pipeline, row
  copy, runners, statistics, previews;
* at the top: `rssim.commands` (one module a subcommand: its flags and its run) and
  `rssim.cli`, which builds the parser from their table and dispatches.
"""

__version__ = "0.8.0"  # the one home of the version (pyproject.toml reads it)
