"""The synthetic RGB-D furniture generator: layout -> scene -> render -> sensors -> Sample."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import numpy as np

from furniseg.core.types import Sample
from furniseg.data.layout import make_layout
from furniseg.data.params import GeneratorParams
from furniseg.data.parts import Layout
from furniseg.data.render import Camera, render
from furniseg.data.scene import Scene, ViewRange, build_scene
from furniseg.data.sensor import camera_rgb, kinect_depth


def layout_for(params: GeneratorParams, index: int) -> tuple[Layout, np.random.Generator]:
    """The furniture of image ``index`` and the random state that goes on to render it."""
    rng = np.random.default_rng([params.seed, index, 0x5EED])
    for _ in range(20):  # a layout without any element is rare; draw again
        layout = make_layout(rng, params.mix)
        if layout.cells:
            break
    return layout, rng


def generate_sample(params: GeneratorParams, index: int) -> Sample:
    """Image ``index`` of the set: depends only on (params, index), so any subset of a set
    can be regenerated on its own."""
    layout, rng = layout_for(params, index)
    cam = Camera(params.focal, params.width, params.height)
    view, view_rng = None, None
    if params.angled > 0.0:  # its own random state: the head-on images stay those of angled=0
        view_rng = np.random.default_rng([params.seed, index, 0x7E3A])
        if view_rng.random() < params.angled:
            view = ViewRange(params.yaw_max, params.pitch_max, params.height_min, params.height_max)
    scene = build_scene(
        layout,
        cam,
        rng,
        params.distance_min,
        params.distance_max,
        params.p_objects,
        params.mix,
        view,
        view_rng,
    )
    cam = scene.cam  # turned for an angled view; the intrinsics are the same
    out = _render(scene, cam, params.supersample)
    rgb = camera_rgb(out["rgb"], rng, params.noise, params.p_jpeg)
    if params.depth_noise:
        depth = kinect_depth(out["depth"], out["cos"], rng, out["missing"])
    else:
        depth = (np.rint(out["depth"] * 1000.0) / 1000.0).astype(np.float32)
    stem = f"synth_{index:04d}"
    return Sample(
        id=index + 1,
        stem=stem,
        rgb=rgb,
        depth=depth,
        front_quad=scene.front_quad,
        boxes=scene.boxes,
        labels=scene.labels,
        file_name=f"rgb/{stem}.png",
        meta={
            "archetype": layout.archetype,
            "distance_m": round(scene.distance, 4),
            "intrinsics": {"fx": cam.f, "fy": cam.f, "cx": cam.cx, "cy": cam.cy},
            "view": {k: round(float(v), 4) for k, v in scene.view.items()},
            "front_corners": np.round(cam.to_camera(scene.front_corners), 5).tolist(),
            **({"styles": dict(layout.styles)} if params.mix is not None else {}),
        },
        attrs=[a | {"corners": cam.to_camera(a["corners"])} for a in scene.attrs],
    )


def _render(scene: Scene, cam: Camera, s: int) -> dict[str, np.ndarray]:
    """The scene's linear radiance, depth, incidence and missing-reading maps at ``cam``'s
    pixels; ``s`` > 1 casts s x s rays per pixel, evenly over its area, and averages their
    radiance (a box filter, as a sensor pixel integrates light), while depth, incidence and
    missing readings are those of one ray per pixel -- the centre ray for odd ``s`` (then
    exactly the ``s`` = 1 maps), the one a quarter pixel down-right of it for ``s`` = 2 --
    since a depth sensor reports a depth, not a mean of two surfaces'."""
    args = (scene.quads, scene.mats)
    rest = (scene.light, scene.recesses, scene.occluder)
    if s == 1:
        return render(*args, cam, *rest)
    fine = render(
        *args, replace(cam, f=cam.f * s, width=cam.width * s, height=cam.height * s), *rest
    )
    H, W = cam.height, cam.width
    rgb = fine["rgb"].reshape(H, s, W, s, 3).mean(axis=(1, 3), dtype=np.float64)
    c = s // 2
    out = {k: np.ascontiguousarray(v[c::s, c::s]) for k, v in fine.items() if k != "rgb"}
    out["rgb"] = rgb.astype(np.float32)
    return out


def generate(params: GeneratorParams) -> Iterator[Sample]:
    for i in range(params.n):
        yield generate_sample(params, i)
