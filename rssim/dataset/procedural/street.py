"""Procedural dynamic street scenes, domain-randomised from one seed (no drjit).

World axes are Mitsuba's (y up); the street runs along +z, a cross street along x.
Right-hand traffic: lanes towards +z lie at x < 0.  `build_street(config, seed)` draws

* layout: 1-2 lanes per direction with markings, parking strips, sidewalks and curbs, a
  cross street, buildings (`buildings`: walls of brick or windows at their real size,
  cornices, ledges, pitched roofs, a second row behind), shop fascias with lettering,
  posters (scikit-image photographs), poles with lamps and signs, clutter (bins,
  bollards, crates); colours from real palettes (`palette`);
* weathering (`assets`, each texture from a stream of its own): aggregate, patches, cracks
  and worn paint on the road, speckle, dirt, stains and worn edges on the paving slabs,
  grime and rain streaks on the facades;
* fine structure (`scenery`): trees of alpha-cut leaf cards (with ``[scenery]
  swaying_trees``, the nearest crowns sway in the wind, each on a track of its own),
  railings, picket fences, bollard rows, overhead cables, parked cars, a cloud deck;
* motion: the ego camera (handheld shake, walking with gait bob, panning, driving with
  vibration; 6-DoF rotation shake in every mode), vehicles on lanes and on the cross
  street (yaw-rate turns), cyclists on spoked wheels, pedestrians on sidewalks and
  crossings (gait bob), spinning signs; with ``[objects] articulated`` the wheels roll and
  the legs and arms swing, each part on a track of its own; every moving thing is a
  keyframed ``<animation name="to_world">``;
* lighting: sun + sky (``sunsky``; elevation, azimuth, turbidity) under clouds, an
  overcast sky, or night: a dim sky and the lamp poles' heads as area lights on AC mains
  (``flicker``);
  materials diffuse, glossy (plastic) and metal (roughconductor).

It returns the scene XML and its assets; `write_street` puts both in a folder so that
``rssim render scene.xml`` reproduces the sequence.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from ...description.motion import keyframe_times
from ...description.timing import SensorTiming
from ..config import GenerateConfig
from . import assets as A
from . import buildings, lighting, movers, scenery
from . import snippets as X
from .batching import StaticBatch
from .palette import GROUND, STREET_PAINT, pick
from .street_parts import EgoCamera, Road


@dataclass
class Asset:
    name: str  # file name under assets/
    data: np.ndarray | trimesh.Trimesh | bytes  # (H, W, 3) float image, a mesh or a file
    source: str
    licence: str


@dataclass
class StreetScene:
    xml: str
    assets: list[Asset] = field(default_factory=list)
    summary: dict = field(default_factory=dict)


class _Builder:
    def __init__(self, cfg: GenerateConfig, seed: int, merge_static: bool = True):
        self.cfg = cfg
        self.seed = seed
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0x57EE7]))
        self.lamps: list = []  # centre of each lamp head, lit at night
        self.pole_tops: list = []  # where the overhead cables hang
        # the lens from its own stream: drawing it leaves every other draw of the scene alone
        lens_rng = np.random.default_rng(np.random.SeedSequence([seed, 0x1E45]))
        self.lens = (X.draw(lens_rng, cfg.render.lens_k1), X.draw(lens_rng, cfg.render.lens_k2))
        r = cfg.render
        self.t_end = (r.frames - 1) / r.frame_rate
        timing = SensorTiming.from_params(
            r.width,
            r.height,
            r.frame_rate,
            r.exposure_time,
            r.gs_exposure_time,
            readout_time=r.readout_time,
            where="[render]",
        )
        self.t_lo, self.t_hi = timing.frames_span(0, r.frames - 1)
        self.t_mid = self.t_end / 2
        self.shapes: list[str] = []
        self.static = StaticBatch(merge_static)  # static meshes, one shape per material at the end
        self.assets: list[Asset] = []
        self.summary: dict = {}
        self._road: Road | None = None
        self._camera: EgoCamera | None = None

    @property
    def road(self) -> Road:
        """The cross-section (`layout`, the first step: everything stands on it)."""
        if self._road is None:
            raise RuntimeError("layout() draws the road before anything stands on it")
        return self._road

    @property
    def camera(self) -> EgoCamera:
        """The ego camera (`movers.ego`, right after the layout: scenery keeps off its track)."""
        if self._camera is None:
            raise RuntimeError("movers.ego() places the camera before scenery avoids its track")
        return self._camera

    def blocks_camera(
        self, x: float, z0: float, z1: float | None = None, margin: float = 1.0
    ) -> bool:
        """Whether a static object at x spanning z0..z1 (m) would stand within ``margin`` of
        the camera's track (a walking camera would pass through it; a close one fills the
        frame with hundreds of pixels of displacement): such objects are left out."""
        z1 = z0 if z1 is None else z1
        track = np.array([[m[0, 3], m[2, 3]] for m in self.camera.matrices])
        near = (
            (np.abs(track[:, 0] - x) < margin)
            & (track[:, 1] > min(z0, z1) - margin)
            & (track[:, 1] < max(z0, z1) + margin)
        )
        return bool(near.any())

    def times(self, dt: float) -> np.ndarray:
        return keyframe_times(self.t_lo, self.t_hi, dt)

    def texture(
        self, name: str, data, source: str | None = None, licence: str | None = None
    ) -> str:
        self.assets.append(
            Asset(name, data, source or "procedural", licence or A.PROCEDURAL_LICENCE)
        )
        return name

    def stream(self, *key: int) -> np.random.Generator:
        """A random stream of the street's own for one kind of draw (``key``: a tag, then
        any indices): what it draws leaves the main stream -- and so the layout, motion and
        light -- where they were."""
        return np.random.default_rng(np.random.SeedSequence([self.seed, *key]))

    def wear(self, name: str) -> np.random.Generator:
        """The stream of a texture's weathering (``name``'s own)."""
        return self.stream(0x3EA2, zlib.crc32(name.encode()))

    def photo(self, key: str, name: str, tint=None) -> str:
        src = A.PHOTOS[key]
        return self.texture(name, A.photo(key, tint=tint), src[1], src[2])

    def mesh(self, name: str, mesh) -> str:
        self.assets.append(Asset(name, mesh, "procedural (trimesh)", A.PROCEDURAL_LICENCE))
        return f'<string name="filename" value="assets/{name}"/>\n    '

    # ---- layout --------------------------------------------------------------------
    def layout(self):
        rng, sc = self.rng, self.cfg.scenery
        lanes = X.draw_count(rng, sc.lanes)
        half = lanes * X.LANE_WIDTH + X.PARKING  # a parking strip along each kerb
        z_cross = rng.uniform(18, 45)
        self._road = Road(lanes, X.PARKING, half, z_cross, X.LANE_WIDTH * rng.integers(1, 3))
        road = self.road
        road, tile = (
            A.asphalt(
                rng,
                self.road.lanes,
                self.road.lanes * X.LANE_WIDTH / self.road.half,
                self.wear("asphalt.png"),
            ),
            A.ASPHALT_TILE,
        )
        # the texture spans the road's width; repeated along it so that its pixels are square
        along = 200 / (2 * self.road.half * tile[0] / tile[1])
        self.shapes.append(
            X.shape(
                "rectangle",
                X.static(X.pose(X.rot_x(-np.pi / 2), [0, 0, 60], [self.road.half, 100, 1])),
                X.textured(self.texture("asphalt.png", road), 1, along),
            )
        )
        self.shapes.append(
            X.shape(
                "rectangle",
                X.static(
                    X.pose(
                        X.rot_x(-np.pi / 2),
                        [0, -0.005, self.road.z_cross],
                        [80, self.road.cross_half, 1],
                    )
                ),
                X.diffuse(np.full(3, rng.uniform(0.12, 0.2))),
            )
        )
        kind = str(rng.choice(["gravel", "grass"]))
        ground = self.photo(kind, "ground.png", tint=pick(GROUND[kind], rng.random(3)))
        self.shapes.append(
            X.shape(
                "rectangle",
                X.static(X.pose(X.rot_x(-np.pi / 2), [0, -0.02, 60], [300, 300, 1])),
                X.textured(ground, 150, 150),
            )
        )  # a 4 m photo tile
        pav, slab = A.pavement(rng, self.wear("pavement.png"))
        for side in (-1, 1):
            x = side * (self.road.half + X.SIDEWALK / 2)
            self.shapes.append(
                X.shape(
                    "cube",
                    X.static(
                        X.pose(np.eye(3), [x, X.CURB / 2, 60], [X.SIDEWALK / 2, X.CURB / 2, 100])
                    ),
                    X.textured(
                        self.texture("pavement.png", pav) if side < 0 else "pavement.png",
                        X.SIDEWALK / slab,
                        200 / slab,
                    ),
                )
            )
        self.summary.update(
            lanes_per_direction=self.road.lanes, cross_street_z=round(float(self.road.z_cross), 3)
        )

    def street_furniture(self):
        rng, sc = self.rng, self.cfg.scenery
        signs = [self.texture(f"sign_{i}.png", A.sign(rng)) for i in range(3)]
        kerb = self.road.half + 0.5
        scenery.trees(self)
        for _ in range(X.draw_count(rng, sc.poles)):
            side = rng.choice([-1, 1])
            x, z, h = side * kerb, rng.uniform(-10, 120), rng.uniform(4, 8)
            if self.blocks_camera(x, z):
                continue
            self.static.add_primitive(
                "cylinder",
                X.pose(X.rot_x(-np.pi / 2), [x, 0, z], [0.08, 0.08, h]),
                X.metal(str(rng.choice(["Al", "Cr"])), rng.uniform(0.05, 0.4)),
            )
            self.static.add_primitive(
                "cube",
                X.pose(np.eye(3), [x - side * 0.9, h, z], [1.0, 0.08, 0.15]),
                X.metal("Al", 0.3),
            )
            self.lamps.append([x - side * 1.4, h - 0.09, z])
            self.pole_tops.append([x, h - 0.3, z])
        for _ in range(X.draw_count(rng, sc.signs)):
            side = rng.choice([-1, 1])
            x, z = side * kerb, rng.uniform(0, 100)
            if self.blocks_camera(x, z):
                continue
            self.static.add_primitive(
                "cylinder",
                X.pose(X.rot_x(-np.pi / 2), [x, 0, z], [0.04, 0.04, 2.2]),
                X.metal("Al", 0.2),
            )
            face = X.rot_y(np.pi + rng.uniform(-0.3, 0.3))  # facing -z: towards oncoming view
            self.shapes.append(
                X.shape(
                    "rectangle",
                    X.static(X.pose(face, [x, 2.4, z], [0.35, 0.35, 1])),
                    f'<bsdf type="twosided">{X.textured(str(rng.choice(signs)))}</bsdf>',
                )
            )
        for _ in range(X.draw_count(rng, sc.clutter)):
            side = rng.choice([-1, 1])
            x, z = (
                side * (self.road.half + rng.uniform(0.4, X.SIDEWALK - 0.3)),
                rng.uniform(-5, 100),
            )
            kind = rng.random()
            colour = pick(STREET_PAINT, rng.random(3))
            mat = [
                X.diffuse(colour),
                X.glossy(colour, rng.uniform(0.05, 0.4)),
                X.metal(str(rng.choice(["Cr", "Cu", "W"])), rng.uniform(0.1, 0.5)),
            ][int(rng.integers(3))]
            if self.blocks_camera(x, z):
                continue
            if kind < 0.5:  # bin / crate
                s = rng.uniform(0.25, 0.6, 3)
                self.static.add_primitive(
                    "cube", X.pose(X.rot_y(rng.uniform(0, np.pi)), [x, X.CURB + s[1], z], s), mat
                )
            else:  # bollard
                self.static.add_primitive(
                    "cylinder", X.pose(X.rot_x(-np.pi / 2), [x, X.CURB, z], [0.1, 0.1, 0.9]), mat
                )

    def _lens_xml(self) -> str:
        """k1/k2 only for a real lens: pinhole scenes keep the bytes (and job keys) they had."""
        if self.lens == (0.0, 0.0):
            return ""
        return f'\n    <float name="k1" value="{self.lens[0]:.5f}"/><float name="k2" value="{self.lens[1]:.5f}"/>'

    def sensor(self) -> str:
        r = self.cfg.render
        return f'''  <sensor type="rolling_shutter">
    <float name="fov" value="{self.camera.fov:.4f}"/>
    <string name="fov_axis" value="x"/>{self._lens_xml()}
    <float name="frame_rate" value="{_exact(r.frame_rate)}"/>
    <float name="exposure_time" value="{_exact(r.exposure_time)}"/>
    <float name="gs_exposure_time" value="{_exact(r.gs_exposure_time)}"/>
    <float name="readout_time" value="{_exact(r.readout_time)}"/>
    <string name="readout_direction" value="top_to_bottom"/>
    {X.animated(self.camera.times, self.camera.matrices)}
    <sampler type="{r.sampler}"><integer name="sample_count" value="{r.spp}"/></sampler>
    <film type="hdrfilm">
      <integer name="width" value="$width"/>
      <integer name="height" value="$height"/>
      <rfilter type="box"/>
    </film>
  </sensor>'''

    def build(self, seed: int) -> StreetScene:
        self.layout()
        self._camera = movers.ego(self)
        buildings.blocks(self)
        self.street_furniture()
        for add in (
            scenery.railings,
            scenery.fences,
            scenery.bollard_rows,
            scenery.overhead_wires,
            scenery.parked_cars,
            scenery.clouds,
        ):
            add(self)
        self.static.emit(self)
        movers.vehicles(self)
        movers.pedestrians(self)
        movers.cyclists(self)
        movers.spinners(self)
        light = lighting.light(self)
        r = self.cfg.render
        head = (
            f"<!-- rssim procedural street, seed {seed}; {self.summary['ego']['mode']} camera.\n"
            f"     Regenerate: rssim generate (see meta.json); render: rssim render scene.xml -->\n"
        )
        xml = (
            head + '<scene version="3.0.0">\n'
            f'  <default name="width" value="{r.width}"/>\n  <default name="height" value="{r.height}"/>\n'
            f'  <integrator type="path"><integer name="max_depth" value="{r.max_depth}"/>'
            f'<integer name="rr_depth" value="{r.rr_depth}"/></integrator>\n'
            + self.sensor()
            + "\n"
            + light
            + "\n"
            + "\n".join(self.shapes)
            + "\n</scene>\n"
        )
        return StreetScene(xml, self.assets, self.summary)


def _exact(value: float) -> str:
    """A timing value as short as ``:g`` writes it where that is exact, else to the last
    digit (a frame-long readout at 15 fps must not round past the frame period)."""
    short = f"{value:g}"
    return short if float(short) == value else repr(float(value))


def build_street(cfg: GenerateConfig, seed: int, merge_static: bool = True) -> StreetScene:
    """The scene of one sequence: a function of (config, seed) alone.  ``merge_static``
    False: each static part its own shape (`batching.StaticBatch`), the same street
    otherwise."""
    return _Builder(cfg, seed, merge_static).build(seed)


def write_street(scene: StreetScene, folder: Path) -> Path:
    """Write assets/ and scene.xml (last) into ``folder``; returns the scene path."""
    from ...io import atomic_path, remove_stale_temps, write_exr
    from ...layout import RenderFolder

    xml_path = RenderFolder(folder).scene
    remove_stale_temps(folder / "assets", [a.name for a in scene.assets])  # a killed run's
    remove_stale_temps(folder, [xml_path.name])
    for a in scene.assets:
        path = folder / "assets" / a.name
        if isinstance(a.data, np.ndarray) and path.suffix == ".exr":  # float: a palette
            write_exr(path, a.data)
        elif isinstance(a.data, np.ndarray):
            A.save_png(path, a.data)
        elif isinstance(a.data, bytes):  # a file copied as it is (an HDRI sky)
            with atomic_path(path) as tmp:
                tmp.write_bytes(a.data)
        else:
            A.save_mesh(path, a.data)
    with atomic_path(xml_path) as tmp:
        tmp.write_text(scene.xml)
    return xml_path
