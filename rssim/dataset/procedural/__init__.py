"""Procedural dynamic scenes for `rssim generate` (descriptions only: no drjit).

`street.build_street(config, seed)` draws a street and `write_street` writes its scene;
the steps it runs are modules of their own:

* `street_parts` -- the typed parts later steps stand on (the road's cross-section, the
  ego camera);
* `buildings` -- the blocks along the sidewalks and the row behind, one mesh per material;
* `scenery` -- the fine structure: railings, fences, bollards, cables, trees, parked
  cars, signs;
* `movers` -- what moves: the ego camera's keyframes, vehicles, cyclists, walkers;
* `lighting` -- sun and sky, overcast, night lamps, image-based skies;
and what they are built from:
* `meshes` -- trimesh meshes (railings, trees, cars, people, limbs), in metres;
* `snippets` -- Mitsuba XML snippets (shapes, transforms, materials), the 4x4 poses they
  take, the street's shared dimensions and draws from config ranges;
* `assets` -- textures (numpy, Pillow); `palette` -- real colours.
"""
