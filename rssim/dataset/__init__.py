"""Datasets: `rssim generate` and `rssim synth-rowcopy` (planning, procedural streets,
runners, the camera pipeline, row copy) and what reads them back (statistics, previews)."""
