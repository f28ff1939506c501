"""RGB-D camera renderer for simulator worlds: exact geometry, then a PrimeSense/Kinect-like sensor model.

Geometry: every planar surface (floor, wall faces and caps and tops, posters, object faces) is a
polygon with a baked texture (the texture tiled over the face, multiplied by the world's static
lighting, which is exact for diffuse surfaces and lights that do not move). A face is drawn by
projecting it, warping its texture with the plane's homography (cv2.warpPerspective, only over the
face's bounding box), and taking depth from the plane equation (inverse depth is affine in pixel
coordinates on a plane), z-buffered. Balls are analytic spheres.

Sensor model (`SensorModel.apply`): depth is valid only in [depth_min, depth_max] (0 = invalid);
axial noise sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m (Nguyen, Izadi, Lovell 2012, Kinect v1);
disparity quantised to 1/8 pixel with focal*baseline = 580 px * 0.075 m (Kinect v1), which gives
z^2/348 m steps; missing returns at grazing angles (cos < 0.15 ramps to always missing at 0.06), at
depth discontinuities, on hollow objects (the report: invisible to the PrimeSense), and sparse
speckle dropouts. Colour gets Gaussian noise per channel. All randomness comes from the
`np.random.Generator` passed in.

Frames: T_world_camera is the optical frame (z forward, x right, y down) in the world frame, 4x4.
Outputs: rgb (H, W, 3) uint8 RGB, depth (H, W) float32 metres (0 = invalid).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from replay import textures as tx
from replay.world import World
from runtime.camera import CameraModel

BACKGROUND_RGB = (196, 198, 204)  # what is above low walls: a plain, featureless room
Z_NEAR = 0.02  # m, geometric near plane (the sensor's own minimum is depth_min)


@dataclass
class Face:
    """Planar polygon: corners (K, 3) world; texture frame origin p0, eu (right), ev (down) unit vectors;
    outward normal n; baked RGB texture with px_per_m_u texture pixels per metre along eu, px_per_m_v along ev."""

    corners: np.ndarray
    p0: np.ndarray
    eu: np.ndarray
    ev: np.ndarray
    n: np.ndarray
    image: np.ndarray
    px_per_m_u: float
    px_per_m_v: float
    hollow: bool = False
    two_sided: bool = False
    label: str = ""
    convex: bool = True


@dataclass
class Sphere:
    centre: np.ndarray
    radius: float
    rgb: np.ndarray
    hollow: bool = False


def _lighting(world: World, pts: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Diffuse brightness factor at points (..., 3) with normal n: ambient + sum I cos / (1 + (d/f)^2)."""
    L = np.full(pts.shape[:-1], world.lights.ambient, np.float32)
    for lp in world.lights.points:
        d = np.array([lp.x, lp.y, lp.z]) - pts
        dist = np.linalg.norm(d, axis=-1) + 1e-9
        cos = np.clip((d @ n) / dist, 0.0, 1.0)
        L += (lp.intensity * cos / (1.0 + (dist / lp.falloff) ** 2)).astype(np.float32)
    return L


def _bake(world: World, corners: np.ndarray, n: np.ndarray, ev: np.ndarray, tex: tx.Texture,
          px_per_m: float, label: str = "", hollow: bool = False, two_sided: bool = False,
          stretch: bool = False) -> Face:
    """Build a face: tile `tex` over the polygon (or stretch it once when `stretch`), apply lighting."""
    n = n / np.linalg.norm(n)
    ev = ev / np.linalg.norm(ev)
    eu = np.cross(n, ev)
    s = corners @ eu
    t = corners @ ev
    p0 = corners[0] + (s.min() - s[0]) * eu + (t.min() - t[0]) * ev
    sw, th = float(s.max() - s.min()), float(t.max() - t.min())
    ppm = px_per_m if not tex.featureless else min(px_per_m, 20.0)
    W = max(int(math.ceil(sw * ppm)), 2)
    H = max(int(math.ceil(th * ppm)), 2)
    ppm_u, ppm_v = W / sw, H / th
    jj = (np.arange(W, dtype=np.float32) + 0.5) / ppm_u
    ii = (np.arange(H, dtype=np.float32) + 0.5) / ppm_v
    th_px, tw_px = tex.image.shape[:2]
    if stretch:
        mu = jj / sw * tw_px - 0.5
        mv = ii / th * th_px - 0.5
    else:
        mu = np.mod(jj, tex.tile_w) / tex.tile_w * tw_px - 0.5
        mv = np.mod(ii, tex.tile_h) / tex.tile_h * th_px - 0.5
    mapx = np.broadcast_to(mu[None, :], (H, W)).astype(np.float32)
    mapy = np.broadcast_to(mv[:, None], (H, W)).astype(np.float32)
    img = cv2.remap(tex.image, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    # lighting on a coarse grid (every ~5 cm), smoothly resized
    gu = max(int(sw / 0.05), 2)
    gv = max(int(th / 0.05), 2)
    su = np.linspace(0, sw, gu)
    tv = np.linspace(0, th, gv)
    pts = p0[None, None, :] + su[None, :, None] * eu + tv[:, None, None] * ev
    L = cv2.resize(_lighting(world, pts, n), (W, H), interpolation=cv2.INTER_LINEAR)
    img = np.clip(img.astype(np.float32) * L[:, :, None], 0, 255).astype(np.uint8)
    d = np.stack([s, t], axis=1)
    e = np.roll(d, -1, axis=0) - d
    cr = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    convex = bool((cr >= -1e-12).all() or (cr <= 1e-12).all())
    return Face(corners.astype(np.float64), p0, eu, ev, n, img, ppm_u, ppm_v, hollow, two_sided, label, convex)


class Scene:
    """A world turned into renderable faces and spheres (built once; rendering is read-only)."""

    def __init__(self, world: World, px_per_m: float = 200.0, floor_px_per_m: float = 100.0):
        self.world = world
        self.faces: list[Face] = []
        self.spheres: list[Sphere] = []
        cache: dict[str, tx.Texture] = {}

        def tex(name: str) -> tx.Texture:
            if name not in cache:
                cache[name] = tx.texture_for(name, world.textures)
            return cache[name]

        up = np.array([0.0, 0.0, 1.0])
        down = -up
        xmin, ymin, xmax, ymax = world.bounds
        floor = np.array([[xmin, ymin, 0], [xmax, ymin, 0], [xmax, ymax, 0], [xmin, ymax, 0]], float)
        self.faces.append(_bake(world, floor, up, np.array([0.0, -1.0, 0.0]), tex(world.floor_texture),
                                floor_px_per_m, "floor"))
        for i, w in enumerate(world.walls):
            p = w.polygon()  # (a2 - nh, b2 - nh, b2 + nh, a2 + nh)
            z0, z1 = 0.0, w.height
            u = p[1] - p[0]
            u = u / np.linalg.norm(u)
            nl = np.array([-u[1], u[0], 0.0])
            u3 = np.array([u[0], u[1], 0.0])

            def quad(q0, q1, h0=z0, h1=z1):
                return np.array([[*q0, h1], [*q1, h1], [*q1, h0], [*q0, h0]], float)

            t_left = w.texture_left or w.texture
            t_right = w.texture_right or w.texture
            t_caps = w.texture_caps or w.texture
            self.faces.append(_bake(world, quad(p[0], p[1]), -nl, down, tex(t_right), px_per_m, f"wall{i}.right"))
            self.faces.append(_bake(world, quad(p[2], p[3]), nl, down, tex(t_left), px_per_m, f"wall{i}.left"))
            self.faces.append(_bake(world, quad(p[1], p[2]), u3, down, tex(t_caps), px_per_m, f"wall{i}.cap_b"))
            self.faces.append(_bake(world, quad(p[3], p[0]), -u3, down, tex(t_caps), px_per_m, f"wall{i}.cap_a"))
            top = np.column_stack([p, np.full(4, z1)])
            self.faces.append(_bake(world, top, up, -nl, tex(t_caps), px_per_m, f"wall{i}.top"))
        for k, ps in enumerate(world.posters):
            c, s = math.cos(ps.theta), math.sin(ps.theta)
            nrm = np.array([c, s, 0.0])
            right = np.array([s, -c, 0.0])  # viewer facing the poster sees this direction as image-right
            ctr = np.array([ps.x, ps.y, 0.0]) + 0.003 * nrm
            hw = 0.5 * ps.width
            q = np.array([ctr - hw * right + [0, 0, ps.z + ps.height], ctr + hw * right + [0, 0, ps.z + ps.height],
                          ctr + hw * right + [0, 0, ps.z], ctr - hw * right + [0, 0, ps.z]])
            self.faces.append(_bake(world, q, nrm, down, tex(ps.texture), px_per_m, f"poster{k}", stretch=True))
        for o in world.objects:
            col = np.array(o.rgb, np.float32)
            if o.kind == "ball":
                r = 0.5 * o.size
                self.spheres.append(Sphere(np.array([o.x, o.y, r]), r, col, o.hollow))
                continue
            paint = tx.Texture(np.broadcast_to(col.astype(np.uint8), (4, 4, 3)).copy(), 1.0, 1.0, featureless=True)
            outline = o.footprint(n_circle=16)
            hgt = o.height()
            K = len(outline)
            two = o.kind == "hollow_cube"
            for j in range(K):
                a, b = outline[j], outline[(j + 1) % K]
                d = b - a
                nrm = np.array([d[1], -d[0], 0.0]) / np.linalg.norm(d)  # outward for a CCW outline
                q = np.array([[*a, hgt], [*b, hgt], [*b, 0.0], [*a, 0.0]])
                self.faces.append(_bake(world, q, nrm, down, paint, px_per_m, f"{o.id}.side{j}", o.hollow, two))
            if o.kind != "hollow_cube":
                top = np.column_stack([outline, np.full(K, hgt)])
                self.faces.append(_bake(world, top, up, np.array([0.0, -1.0, 0.0]), paint, px_per_m, f"{o.id}.top",
                                        o.hollow))
        self._stack()

    def _stack(self) -> None:
        """Padded arrays of all faces for vectorised culling."""
        kmax = max(len(f.corners) for f in self.faces)
        C = np.zeros((len(self.faces), kmax, 3))
        for i, f in enumerate(self.faces):
            k = len(f.corners)
            C[i, :k] = f.corners
            C[i, k:] = f.corners[-1]
        self._corners = C
        self._normals = np.array([f.n for f in self.faces])
        self._p0 = np.array([f.p0 for f in self.faces])
        self._two = np.array([f.two_sided for f in self.faces])


@dataclass
class RenderBuffers:
    """Ideal (noise-free) render: rgb uint8, depth float32 m (inf = nothing), cos of incidence, hollow mask."""

    rgb: np.ndarray
    depth: np.ndarray
    cos: np.ndarray
    hollow: np.ndarray


def _clip_near(P: np.ndarray, znear: float) -> np.ndarray:
    """Sutherland-Hodgman clip of a camera-frame polygon (K, 3) to z >= znear."""
    out = []
    K = len(P)
    for i in range(K):
        a, b = P[i], P[(i + 1) % K]
        ina, inb = a[2] >= znear, b[2] >= znear
        if ina:
            out.append(a)
        if ina != inb:
            t = (znear - a[2]) / (b[2] - a[2])
            out.append(a + t * (b - a))
    return np.array(out) if out else np.zeros((0, 3))


class Renderer:
    """Renders a Scene for fixed intrinsics; holds per-intrinsics lookup tables."""

    def __init__(self, scene: Scene, intr: CameraModel):
        self.scene = scene
        self.intr = intr
        W, H = intr.width, intr.height
        self._u = np.arange(W, dtype=np.float32)
        self._v = np.arange(H, dtype=np.float32)
        xs = (self._u - intr.cx) / intr.fx
        ys = (self._v - intr.cy) / intr.fy
        self._raynorm = np.sqrt(xs[None, :] ** 2 + ys[:, None] ** 2 + 1.0).astype(np.float32)
        self._K = intr.K()

    def render(self, T_world_camera: np.ndarray) -> RenderBuffers:
        """Ideal RGB, depth [m] (inf where nothing), incidence cosine, hollow mask for the optical-frame pose."""
        intr = self.intr
        W, H = intr.width, intr.height
        T_cw = np.linalg.inv(np.asarray(T_world_camera, float))
        R, t = T_cw[:3, :3], T_cw[:3, 3]
        cam = np.asarray(T_world_camera, float)[:3, 3]
        rgb = np.empty((H, W, 3), np.uint8)
        rgb[:] = BACKGROUND_RGB
        zbuf = np.full((H, W), np.inf, np.float32)
        cosb = np.ones((H, W), np.float32)  # incidence cosine of spheres (planes: from fid below)
        fid = np.full((H, W), -1, np.int16)  # which plane face a pixel shows (-1: none / a sphere)
        c_abs = np.zeros(len(self.scene.faces) + 1, np.float32)  # |distance| of each face's plane; [-1] = 0
        hol = np.zeros((H, W), bool)
        sc = self.scene
        # vectorised culling: back faces, entirely behind the camera, entirely outside the image
        facing = np.einsum("ij,ij->i", sc._normals, cam[None, :] - sc._p0) > 1e-9
        facing |= sc._two
        Xc = sc._corners @ R.T + t
        z = Xc[..., 2]
        front = (z > Z_NEAR).any(axis=1)
        allfront = (z > Z_NEAR).all(axis=1)
        zs = np.where(z > Z_NEAR, z, 1.0)
        u = intr.fx * Xc[..., 0] / zs + intr.cx
        v = intr.fy * Xc[..., 1] / zs + intr.cy
        outside = allfront & ((u.max(1) < 0) | (u.min(1) > W) | (v.max(1) < 0) | (v.min(1) > H))
        keep = np.nonzero(facing & front & ~outside)[0]
        Kmat = self._K
        shift = 4
        sfac = float(1 << shift)
        for i in keep:
            f = sc.faces[i]
            P = f.corners @ R.T + t
            if not allfront[i]:
                P = _clip_near(P, Z_NEAR)
                if len(P) < 3:
                    continue
            pu = intr.fx * P[:, 0] / P[:, 2] + intr.cx
            pv = intr.fy * P[:, 1] / P[:, 2] + intr.cy
            x0 = max(int(math.floor(pu.min())), 0)
            x1 = min(int(math.ceil(pu.max())) + 1, W)
            y0 = max(int(math.floor(pv.min())), 0)
            y1 = min(int(math.ceil(pv.max())) + 1, H)
            if x1 <= x0 or y1 <= y0:
                continue
            w, h = x1 - x0, y1 - y0
            if f.convex:
                inside = self._convex_mask(pu, pv, x0, x1, y0, y1)
            else:
                mask = np.zeros((h, w), np.uint8)
                pts = np.round(np.stack([pu - x0, pv - y0], axis=1) * sfac).astype(np.int32)
                np.clip(pts, -(1 << 26), 1 << 26, out=pts)
                cv2.fillPoly(mask, [pts], 1, lineType=cv2.LINE_8, shift=shift)
                inside = mask != 0
            # plane in the camera frame: n_c . X = c
            n_c = R @ f.n
            X0 = R @ f.p0 + t
            c = float(n_c @ X0)
            if abs(c) < 1e-9:
                continue  # seen edge-on
            A = n_c[0] / (intr.fx * c)
            B = n_c[1] / (intr.fy * c)
            C0 = (n_c[2] - n_c[0] * intr.cx / intr.fx - n_c[1] * intr.cy / intr.fy) / c
            inv_z = (A * self._u[x0:x1])[None, :] + (B * self._v[y0:y1] + C0)[:, None]
            with np.errstate(divide="ignore"):
                zf = 1.0 / inv_z
            zroi = zbuf[y0:y1, x0:x1]
            # (points inside the near-clipped polygon all have z >= Z_NEAR > 0: no sign test needed)
            test = inside & (zf < zroi)
            if not test.any():
                continue
            # homography texture pixel -> ROI pixel
            ppm_u, ppm_v = f.px_per_m_u, f.px_per_m_v
            Hp = Kmat @ np.column_stack([R @ f.eu, R @ f.ev, X0])
            S = np.array([[1 / ppm_u, 0, 0.5 / ppm_u], [0, 1 / ppm_v, 0.5 / ppm_v], [0, 0, 1]])
            Troi = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1.0]])
            Hm = Troi @ Hp @ S
            warped = cv2.warpPerspective(f.image, Hm, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            np.copyto(zroi, zf, where=test)
            np.copyto(rgb[y0:y1, x0:x1], warped, where=test[:, :, None])
            np.copyto(fid[y0:y1, x0:x1], i, where=test)
            c_abs[i] = abs(c)
            if f.hollow:
                hol[y0:y1, x0:x1] |= test
            elif hol[y0:y1, x0:x1].any():
                hol[y0:y1, x0:x1] &= ~test
        for sp in sc.spheres:
            self._sphere(sp, R, t, rgb, zbuf, cosb, hol, fid)
        # on a plane n . X = c the incidence cosine is |c| / (z |ray|), ray = (x/z, y/z, 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            cos_plane = c_abs[fid] / (zbuf * self._raynorm)
        cos = np.where(fid >= 0, cos_plane, cosb)
        return RenderBuffers(rgb, zbuf, cos, hol)

    def _convex_mask(self, pu, pv, x0, x1, y0, y1) -> np.ndarray | bool:
        """Pixels of the ROI whose centres lie inside the convex image polygon (pu, pv) (or within
        1e-3 px of it, so that faces sharing an edge leave no crack). Edges that do not cut the ROI
        are skipped."""
        area = float(np.dot(pu, np.roll(pv, -1)) - np.dot(pv, np.roll(pu, -1)))
        sgn = 1.0 if area > 0 else -1.0
        us = self._u[x0:x1]
        vs = self._v[y0:y1]
        cu = np.array([x0, x1 - 1, x0, x1 - 1], float)
        cv_ = np.array([y0, y0, y1 - 1, y1 - 1], float)
        inside: np.ndarray | bool = True
        K = len(pu)
        for k in range(K):
            ax, ay = pu[k], pv[k]
            bx, by = pu[(k + 1) % K], pv[(k + 1) % K]
            ex, ey = bx - ax, by - ay
            norm = math.hypot(ex, ey)
            if norm < 1e-12:
                continue
            # signed distance of a pixel centre to the edge line, positive inside
            A = -sgn * ey / norm
            B = sgn * ex / norm
            C = -(A * ax + B * ay) + 1e-3
            corners = A * cu + B * cv_ + C
            if corners.min() >= 0:
                continue  # the whole ROI is on the inner side of this edge
            half = (A * us)[None, :] + (B * vs + C)[:, None] >= 0
            inside = half if inside is True else (inside & half)
        return inside

    def _sphere(self, sp: Sphere, R, t, rgb, zbuf, cosb, hol, fid) -> None:
        intr = self.intr
        Cc = R @ sp.centre + t
        r = sp.radius
        if Cc[2] <= r + Z_NEAR:
            return
        cu = intr.fx * Cc[0] / Cc[2] + intr.cx
        cv_ = intr.fy * Cc[1] / Cc[2] + intr.cy
        dist = float(np.linalg.norm(Cc))
        ang = math.asin(min(r / dist, 0.999))
        rad = max(intr.fx, intr.fy) * math.tan(ang) * dist / (Cc[2] - r) + 2  # generous pixel radius
        x0, x1 = max(int(cu - rad), 0), min(int(cu + rad) + 2, intr.width)
        y0, y1 = max(int(cv_ - rad), 0), min(int(cv_ + rad) + 2, intr.height)
        if x1 <= x0 or y1 <= y0:
            return
        dx = ((self._u[x0:x1] - intr.cx) / intr.fx)[None, :]
        dy = ((self._v[y0:y1] - intr.cy) / intr.fy)[:, None]
        dd = dx * dx + dy * dy + 1.0
        b = dx * Cc[0] + dy * Cc[1] + Cc[2]
        disc = b * b - dd * (float(Cc @ Cc) - r * r)
        hit = disc > 0
        lam = (b - np.sqrt(np.maximum(disc, 0))) / dd  # depth z (ray has z = 1)
        zroi = zbuf[y0:y1, x0:x1]
        test = hit & (lam < zroi) & (lam > 0)
        if not test.any():
            return
        Nx = (lam * dx - Cc[0]) / r
        Ny = (lam * dy - Cc[1]) / r
        Nz = (lam - Cc[2]) / r
        cosv = -(Nx * dx + Ny * dy + Nz) / np.sqrt(dd)
        # lighting with world-frame normals (R^T n_c)
        Rt = R.T
        nw = [Rt[k, 0] * Nx + Rt[k, 1] * Ny + Rt[k, 2] * Nz for k in range(3)]
        L = np.full(lam.shape, self.scene.world.lights.ambient, np.float32)
        for lp in self.scene.world.lights.points:
            dvec = np.array([lp.x, lp.y, lp.z]) - sp.centre
            dl = float(np.linalg.norm(dvec)) + 1e-9
            ln = dvec / dl
            L += lp.intensity * np.clip(nw[0] * ln[0] + nw[1] * ln[1] + nw[2] * ln[2], 0, 1) / (1 + (dl / lp.falloff) ** 2)
        col = np.clip(sp.rgb[None, None, :] * L[:, :, None], 0, 255).astype(np.uint8)
        np.copyto(zroi, lam.astype(np.float32), where=test)
        np.copyto(rgb[y0:y1, x0:x1], col, where=test[:, :, None])
        np.copyto(cosb[y0:y1, x0:x1], cosv.astype(np.float32), where=test)
        np.copyto(fid[y0:y1, x0:x1], -1, where=test)
        if sp.hollow:
            hol[y0:y1, x0:x1] |= test
        else:
            hol[y0:y1, x0:x1] &= ~test


@dataclass
class SensorModel:
    """Kinect v1 / PrimeSense-like depth and colour noise (see module docstring). Units m, px, 0..255."""

    depth_min: float = 0.35
    depth_max: float = 4.5
    sigma_a: float = 0.0012  # m
    sigma_b: float = 0.0019  # m / m^2 around 0.4 m
    focal_baseline: float = 580.0 * 0.075  # px * m
    subpixel: float = 8.0  # disparity steps per pixel
    cos_drop_all: float = 0.06  # incidence cosine below which depth is always missing
    cos_drop_start: float = 0.15
    edge_jump: float = 0.04  # relative depth jump in a 3x3 neighbourhood that marks an edge
    edge_drop: float = 0.6
    hollow_drop: float = 0.92
    speckle_drop: float = 0.002
    colour_sigma: float = 2.5  # grey levels
    _bank: dict = field(default_factory=dict, repr=False)

    def _colour_noise(self, shape, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Positive and negative parts of Gaussian colour noise (uint8), cut from a per-shape bank at a
        random offset (the bank is drawn from `rng` the first time a shape is seen)."""
        H, W = shape[:2]
        key = (H, W)
        if key not in self._bank:
            n = rng.normal(0.0, self.colour_sigma, (H + 64, W + 64, 3)).round()
            self._bank[key] = (np.clip(n, 0, 255).astype(np.uint8), np.clip(-n, 0, 255).astype(np.uint8))
        pos, neg = self._bank[key]
        oy, ox = (int(x) for x in rng.integers(0, 64, 2))
        return pos[oy:oy + H, ox:ox + W], neg[oy:oy + H, ox:ox + W]

    def apply(self, buf: RenderBuffers, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Noisy (rgb uint8, depth float32 m with 0 = invalid) from an ideal render."""
        z = buf.depth
        H, W = z.shape
        finite = np.isfinite(z)
        zbig = np.where(finite, z, np.float32(1e3))  # nothing seen = far away, for the edge test
        # axial noise sigma(z) = a + b (z - 0.4)^2
        zn = zbig - np.float32(0.4)
        np.square(zn, out=zn)
        zn *= np.float32(self.sigma_b)
        zn += np.float32(self.sigma_a)
        zn *= rng.standard_normal((H, W), dtype=np.float32)
        zn += zbig
        # disparity quantised to 1/subpixel pixel: z_q = k / round(k / z), k = focal * baseline * subpixel
        k = np.float32(self.focal_baseline * self.subpixel)
        with np.errstate(divide="ignore", invalid="ignore"):
            np.divide(k, zn, out=zn)
            np.rint(zn, out=zn)
            np.divide(k, zn, out=zn)
        # probability of a missing return: grazing incidence ramps from 0 to 1 as cos falls
        p = np.float32(self.cos_drop_start) - buf.cos
        p *= np.float32(1.0 / (self.cos_drop_start - self.cos_drop_all))
        np.clip(p, self.speckle_drop, 1.0, out=p)
        # depth discontinuities (the projector's shadow and mixed pixels)
        k3 = np.ones((3, 3), np.uint8)
        jump = cv2.dilate(zbig, k3)
        jump -= cv2.erode(zbig, k3)
        edge = jump > np.float32(self.edge_jump) * zbig
        np.maximum(p, np.where(edge, np.float32(self.edge_drop), np.float32(0)), out=p)
        if buf.hollow.any():
            np.maximum(p, np.where(buf.hollow, np.float32(self.hollow_drop), np.float32(0)), out=p)
        keep = rng.random((H, W), dtype=np.float32) >= p
        keep &= finite
        keep &= zn >= np.float32(self.depth_min)
        keep &= zn <= np.float32(self.depth_max)
        depth = np.where(keep, zn, np.float32(0.0))
        pos, neg = self._colour_noise(buf.rgb.shape, rng)
        rgb = cv2.subtract(cv2.add(buf.rgb, pos), neg)
        return rgb, depth


class RgbdCamera:
    """Scene + intrinsics + sensor model: `capture(T_world_camera, rng) -> (rgb, depth)`."""

    def __init__(self, world: World | Scene, intr: CameraModel, sensor: SensorModel | None = None):
        self.scene = world if isinstance(world, Scene) else Scene(world)
        self.intr = intr
        self.renderer = Renderer(self.scene, intr)
        self.sensor = sensor or SensorModel(depth_min=intr.depth_min, depth_max=intr.depth_max)

    def capture(self, T_world_camera: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Noisy RGB (H, W, 3) uint8 and depth (H, W) float32 m (0 = invalid)."""
        return self.sensor.apply(self.renderer.render(T_world_camera), rng)

    def ideal(self, T_world_camera: np.ndarray) -> RenderBuffers:
        return self.renderer.render(T_world_camera)


def pose_to_T(x: float, y: float, theta: float) -> np.ndarray:
    """4x4 T_world_base of a planar robot pose (x, y [m], theta [rad])."""
    c, s = math.cos(theta), math.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = (x, y)
    return T


def camera_pose(x: float, y: float, theta: float, T_base_camera: np.ndarray) -> np.ndarray:
    """T_world_camera for the robot at (x, y, theta) with the camera mounted at T_base_camera."""
    return pose_to_T(x, y, theta) @ T_base_camera


def depth_to_mm(depth: np.ndarray) -> np.ndarray:
    """float32 metres (0 invalid) -> uint16 millimetres (0 invalid), as on the bus."""
    return np.clip(np.round(depth * 1000.0), 0, 65535).astype(np.uint16)
