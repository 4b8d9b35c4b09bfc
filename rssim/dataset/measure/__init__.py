"""Measuring datasets, real or rendered, with one instrument: `instrument` (the RS-to-GS
displacement of pairs by optical flow, and the pairs' picture figures), `image_figures`
(edge density, spectrum slope, noise, colour, striping of single images), `stats`
(`rssim stats`: a dataset's figures per split) and `fit` (`rssim calibrate --fit`: the
generator fitted to real pairs by that instrument).  Generation is apart, in
`rssim.dataset`; it imports only `stats.motion_histogram` from here."""
