"""Parameters of the synthetic generator and the cache key derived from them."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields
from typing import Any

from furniseg.core.errors import ConfigError
from furniseg.data.styles import Mix, resolve

# Bump whenever the generator's output changes for the same parameters, so that a cached set
# made by an older generator is never silently reused.
# 1.4: handles, motion, hinge and intrinsics recorded; 1.5: end panels, sinks; 1.6: each
# element's 3D corners recorded (images unchanged); 1.7: angled views (angled, yaw_max,
# pitch_max, height_min/max), the view and front corners recorded (head-on images unchanged)
GENERATOR_VERSION = "1.7"


@dataclass(frozen=True)
class GeneratorParams:
    """Every knob that changes the generated images (all of them enter the cache key)."""

    n: int = 160
    seed: int = 0
    width: int = 640
    height: int = 480
    focal: float = 525.0  # pinhole focal length in pixels (Kinect-like at 640x480)
    distance_min: float = 0.8  # camera to front plane, metres
    distance_max: float = 3.5
    p_jpeg: float = 0.3  # share of images given JPEG block artefacts
    noise: float = 1.0  # scales RGB sensor noise and blur (0 = clean images)
    p_objects: float = 0.5  # chance that an open compartment holds objects
    depth_noise: bool = True  # Kinect noise, quantisation and missing readings
    # rays per pixel side: 1 casts one ray through each pixel's centre (an element's 2-6 mm
    # gap is there or not); s > 1 averages s x s rays per pixel, as a lens and sensor
    # integrate light (a gap narrower than a pixel shows as a fainter line); depth and the
    # sensor model stay those of the pixel's centre ray (odd s) or the one next to it
    supersample: int = 1
    # construction styles (furniseg/data/styles.py): the mix, and a style family left out of
    # it or made the only choice of its kind ("" = none)
    styles: str = "real"
    leave_out: str = ""
    only: str = ""
    # views at an angle: the share of images seen by a camera turned by a yaw and a pitch
    # drawn uniformly up to +-yaw_max, +-pitch_max degrees, from height_min to height_max
    # metres above the floor, aimed at the piece (0: every image head-on)
    angled: float = 0.0
    yaw_max: float = 35.0
    pitch_max: float = 35.0
    height_min: float = 0.5
    height_max: float = 1.8

    def __post_init__(self) -> None:
        checks = [
            (self.n >= 1, "n", "must be >= 1"),
            (self.width >= 64 and self.height >= 48, "width/height", "must be at least 64x48"),
            (self.focal > 0, "focal", "must be > 0"),
            (
                0.3 <= self.distance_min <= self.distance_max,
                "distance_min",
                "need 0.3 <= min <= max",
            ),
            (0.0 <= self.p_jpeg <= 1.0, "p_jpeg", "must be in [0, 1]"),
            (self.noise >= 0.0, "noise", "must be >= 0"),
            (0.0 <= self.p_objects <= 1.0, "p_objects", "must be in [0, 1]"),
            (
                isinstance(self.supersample, int) and 1 <= self.supersample <= 8,
                "supersample",
                "must be an integer in 1..8",
            ),
            (0.0 <= self.angled <= 1.0, "angled", "must be in [0, 1]"),
            (0.0 <= self.yaw_max <= 45.0, "yaw_max", "must be in [0, 45] degrees"),
            (0.0 <= self.pitch_max <= 45.0, "pitch_max", "must be in [0, 45] degrees"),
            (
                0.3 <= self.height_min <= self.height_max <= 2.5,
                "height_min",
                "need 0.3 <= min <= max <= 2.5 metres",
            ),
        ]
        for ok, key, msg in checks:
            if not ok:
                raise ConfigError(f"{key}: {msg} (got {getattr(self, key, None)!r})")
        resolve(self.styles, self.leave_out, self.only)  # names the key it rejects

    @property
    def mix(self) -> Mix | None:
        return resolve(self.styles, self.leave_out, self.only)

    @classmethod
    def keys(cls) -> list[str]:
        return [f.name for f in fields(cls)]

    @classmethod
    def from_strings(cls, args: dict[str, str]) -> GeneratorParams:
        """Parse ``key=value`` command-line strings with the field's type."""
        out: dict[str, Any] = {}
        types = {f.name: f.type for f in fields(cls)}
        for key, raw in args.items():
            if key not in types:
                raise ConfigError(f"{key}: unknown parameter; allowed: {', '.join(cls.keys())}")
            kind = types[key]
            try:
                if kind in ("bool", bool):
                    if raw.lower() not in ("true", "false", "1", "0", "yes", "no"):
                        raise ValueError(raw)
                    out[key] = raw.lower() in ("true", "1", "yes")
                elif kind in ("int", int):
                    out[key] = int(raw)
                elif kind in ("str", str):
                    out[key] = raw
                else:
                    out[key] = float(raw)
            except ValueError:
                raise ConfigError(f"{key}: expected {kind}, got {raw!r}") from None
        return cls(**out)

    def cache_key(self) -> str:
        fields_ = asdict(self)
        blob = json.dumps({"version": GENERATOR_VERSION, **fields_}, sort_keys=True)
        return hashlib.sha1(blob.encode()).hexdigest()[:12]

    def as_dict(self) -> dict[str, Any]:
        return {"generator_version": GENERATOR_VERSION, **asdict(self)}
