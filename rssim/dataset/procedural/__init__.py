"""Procedural dynamic scenes for `rssim generate` (descriptions only: no drjit)."""
