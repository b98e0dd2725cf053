"""Sensor models: Kinect-like depth noise (Nguyen, Izadi & Lovell 2012) and RGB camera
artefacts (exposure, white balance, vignetting, blur, noise, JPEG blocks)."""

from __future__ import annotations

import cv2
import numpy as np

HALF_PI = np.pi / 2


def _normal(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.standard_normal(shape, dtype=np.float32)


def axial_sigma(z: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Axial noise sigma_z(z, theta) in metres (z metres, theta radians)."""
    z = np.asarray(z)
    theta = np.minimum(np.asarray(theta), HALF_PI - 0.02)
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    steep = theta > np.pi / 3
    if np.any(steep):  # the angular term is rare: evaluate it only where it applies
        th, zs = theta[steep], np.maximum(z[steep], 1e-3)
        sigma = np.array(sigma, copy=True)
        sigma[steep] += 0.0001 * th**2 / (np.sqrt(zs) * (HALF_PI - th) ** 2)
    return sigma


def lateral_sigma(theta: np.ndarray) -> np.ndarray:
    """Lateral noise sigma_L(theta) in pixels."""
    theta = np.minimum(np.asarray(theta, dtype=np.float64), HALF_PI - 0.02)
    return 0.8 + 0.035 * theta / (HALF_PI - theta)


def kinect_depth(
    z: np.ndarray,
    cos_theta: np.ndarray,
    rng: np.random.Generator,
    extra_missing: np.ndarray | None = None,
    grazing_deg: tuple[float, float] = (70.0, 86.0),
    edge_drop: float = 0.5,
) -> np.ndarray:
    """Noisy, millimetre-quantised depth with missing readings (0) at grazing angles, depth
    edges and on surfaces the projector pattern does not return from."""
    H, W = z.shape
    theta = np.arccos(np.clip(cos_theta, 0.0, 1.0)).astype(np.float32)
    # lateral noise: each pixel reads the depth at a position jittered by N(0, sigma_L) px,
    # which moves depth edges by about sigma_L as the sensor's edge-location error does
    sl = lateral_sigma(theta)
    rows = np.arange(H, dtype=np.float32)[:, None]
    cols = np.arange(W, dtype=np.float32)[None, :]
    ii = np.clip(np.rint(rows + _normal(rng, (H, W)) * sl), 0, H - 1).astype(np.intp)
    jj = np.clip(np.rint(cols + _normal(rng, (H, W)) * sl), 0, W - 1).astype(np.intp)
    flat = ii * W + jj
    zl, tl = z.ravel()[flat], theta.ravel()[flat]
    out = zl.astype(np.float64) + _normal(rng, (H, W)) * axial_sigma(zl, tl)
    g0, g1 = np.deg2rad(grazing_deg[0]), np.deg2rad(grazing_deg[1])
    p_miss = np.clip((tl - g0) / (g1 - g0), 0.0, 1.0)
    zf = z.astype(np.float32)
    k = np.ones((3, 3), np.uint8)
    jump = cv2.dilate(zf, k) - cv2.erode(zf, k)
    edges = jump > 0.015 + 0.01 * zf
    # the projector sits beside the camera: readings vanish in a band next to depth edges
    band = cv2.dilate(edges.astype(np.uint8), np.ones((1, 3), np.uint8)).astype(bool)
    p_miss[band] = np.maximum(p_miss[band], edge_drop)
    if extra_missing is not None:
        p_miss = np.maximum(p_miss, extra_missing.ravel()[flat])
    p_miss = np.maximum(p_miss, 0.002)
    out[rng.random((H, W), dtype=np.float32) < p_miss] = 0.0
    out[(zl <= 0) | (out < 0.4) | (out > 6.0)] = 0.0
    return (np.rint(out * 1000.0) / 1000.0).astype(np.float32)


def camera_rgb(
    lin: np.ndarray, rng: np.random.Generator, noise: float, p_jpeg: float
) -> np.ndarray:
    """Linear radiance (H, W, 3) -> 8-bit RGB with a camera's imperfections."""
    H, W, _ = lin.shape
    gain = rng.uniform(0.8, 1.35) * rng.uniform(0.93, 1.07, 3)
    img = lin * gain[None, None, :].astype(np.float32)
    yy = ((np.arange(H, dtype=np.float32) - H / 2) / (W / 2)) ** 2
    xx = ((np.arange(W, dtype=np.float32) - W / 2) / (W / 2)) ** 2
    r2 = yy[:, None] + xx[None, :]
    # vignetting and a smooth illumination falloff across the scene (lamp off to one side)
    gx, gy = rng.uniform(-0.35, 0.35, 2)
    ramp = 1.0 + gx * (np.arange(W, dtype=np.float32)[None, :] / W - 0.5)
    ramp = ramp + gy * (np.arange(H, dtype=np.float32)[:, None] / H - 0.5)
    img *= ((1.0 - rng.uniform(0.0, 0.3) * r2) * ramp)[:, :, None]
    img = np.clip(img, 0.0, 1.0) ** (1 / 2.2)  # sRGB-like tone curve
    sigma_blur = noise * rng.uniform(0.0, 1.2)
    if sigma_blur > 0.3:
        img = cv2.GaussianBlur(img, (0, 0), sigma_blur)
    sd = noise * rng.uniform(0.5, 5.0) / 255.0
    img = img + _normal(rng, img.shape) * np.float32(sd) * (0.5 + np.sqrt(img))
    out = np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
    if rng.random() < p_jpeg:
        quality = int(rng.integers(35, 90))
        ok, buf = cv2.imencode(
            ".jpg", cv2.cvtColor(out, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality]
        )
        if ok:
            out = cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    return out
