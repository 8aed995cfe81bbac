"""
Rays against the static geoms of a MuJoCo model, vectorised, with azimuth culling.

What the lidar and the sonar cast into: the obstacles (spheres, vertical cylinders) and the
terrain (the ground plane, the boxes of the land, the shore slopes and the bottom), read
from the compiled model, so the sensors see exactly the surfaces the physics collides
with.  The answer is ``mj_multiRay``'s (the distance to the nearest surface along each
unit ray, -1 for none; from inside a solid, its exit), computed from the same formulas in
numpy: a test checks it against ``mj_multiRay`` ray by ray.

``mj_multiRay`` tests every ray against every geom that could lie within the cutoff; a
BARN world has over 200 posts, so a 720-beam sweep costs 3 ms there.  Here a round geom (a
sphere or an upright cylinder) is tested only against the rays whose azimuth passes its
disc, seen from above (within ``asin(r / d)`` of the direction to its centre, found in the
sorted beam azimuths by binary search), which leaves a few beams per post.  The few boxes
within reach and the planes are tested against every ray.
"""

from typing import Optional

import numpy as np

#: MuJoCo geom types (``mjtGeom``) this caster knows.
PLANE, SPHERE, CYLINDER, BOX = 0, 2, 5, 6
#: Below this, a ray has no horizontal direction (it is tested against every round geom).
_VERTICAL = 1e-9
#: A box wholly this far beyond the cutoff is not tested, m.  ``mj_multiRay`` culls by
#: bounding spheres and so may return ranges a little beyond the cutoff, which a noisy
#: sensor can read as within its range; nothing this far beyond can be read so.
CULL_SLACK = 1.0


class StaticScene:
    """
    The static geoms of ``groups`` in a model, ready to cast rays into.

    :param model: the compiled ``mujoco.MjModel``.
    :param data: its ``MjData`` after ``mj_forward`` (the geoms' world poses).
    :param groups: geom groups to include.
    :param exclude_body: the body whose geoms are never hit (the sensor's own).
    :raises ValueError: a geom of those groups that the caster does not model (another
        type, a tilted cylinder, or one on a moving body other than a sphere or an upright
        cylinder on a mocap body, which is read where it is at each cast); use
        ``mj_multiRay`` there.
    """

    def __init__(self, model, data, groups, exclude_body: int):
        keep = np.isin(model.geom_group, list(groups)) & (model.geom_bodyid != exclude_body)
        ids = np.flatnonzero(keep)
        body = model.geom_bodyid[ids]
        mocap = model.body_mocapid[body] >= 0
        moving = ids[(model.body_weldid[body] != 0) & ~mocap]
        if len(moving):
            raise ValueError(f'geom {int(moving[0])} is on a moving body')
        types = model.geom_type[ids]
        if np.any(mocap & ~np.isin(types, (SPHERE, CYLINDER))):
            raise ValueError('a mocap body holds a geom other than a sphere or a cylinder')
        unknown = ids[~np.isin(types, (PLANE, SPHERE, CYLINDER, BOX))]
        if len(unknown):
            raise ValueError(f'geom {int(unknown[0])} has type {int(model.geom_type[unknown[0]])}')
        pos = data.geom_xpos[ids].copy()
        mat = data.geom_xmat[ids].reshape(-1, 3, 3).copy()
        size = model.geom_size[ids].copy()
        cyl = types == CYLINDER
        if cyl.any() and not np.allclose(mat[cyl][:, :, 2], [0.0, 0.0, 1.0], atol=1e-9):
            raise ValueError('a cylinder is not upright')
        round_ = (types == SPHERE) | cyl
        # geoms on mocap bodies (moving obstacles, translated only) are read again per cast
        self._data = data
        self._round_ids = ids[round_]
        self._moving_rows = np.flatnonzero(mocap[round_])
        self._round_xyz = pos[round_]
        self._round_r = size[round_, 0]
        # an upright cylinder's half height; a sphere's is its radius, but tested as a sphere
        self._round_h = np.where(cyl[round_], size[round_, 1], np.inf)
        self._round_is_cyl = cyl[round_]
        self._round_reach = np.where(cyl[round_], np.hypot(size[round_, 0], size[round_, 1]),
                                     size[round_, 0])
        flat = ~round_
        self._flat_xyz = pos[flat]
        self._flat_rot = mat[flat]                  # columns: the geom's axes in the world
        self._flat_half = size[flat]
        self._flat_is_plane = types[flat] == PLANE

    def cast(self, origin: np.ndarray, dirs: np.ndarray,
             cutoff: float = np.inf) -> np.ndarray:
        """
        Return the distance along each ray to the nearest surface, (N,), -1 for none.

        :param origin: (3,) where the rays start, world frame.
        :param dirs: (N, 3) unit directions, world frame.
        :param cutoff: geoms that lie wholly beyond it are skipped (as ``mj_multiRay``
            does), so a range beyond it may or may not be returned.
        """
        o = np.asarray(origin, dtype=float).reshape(3)
        d = np.asarray(dirs, dtype=float).reshape(-1, 3)
        best = np.full(len(d), np.inf)
        if len(self._round_r):
            self._cast_round(o, d, cutoff, best)
        if len(self._flat_half):
            self._cast_flat(o, d, cutoff, best)
        best[~np.isfinite(best)] = -1.0
        return best

    # ---------------------------------------------------------------- spheres, cylinders
    def _cast_round(self, o, d, cutoff, best) -> None:
        if len(self._moving_rows):
            rows = self._moving_rows
            self._round_xyz[rows] = self._data.geom_xpos[self._round_ids[rows]]
        rel = self._round_xyz - o
        r = self._round_r
        near = np.linalg.norm(rel, axis=1) - self._round_reach <= cutoff
        dist_xy = np.hypot(rel[:, 0], rel[:, 1])
        geoms, rays = _azimuth_pairs(d, np.flatnonzero(near), rel, dist_xy, r)
        if not len(geoms):
            return
        t = _round_hits(o, d[rays], self._round_xyz[geoms], r[geoms], self._round_h[geoms],
                        self._round_is_cyl[geoms])
        hit = t >= 0.0
        np.minimum.at(best, rays[hit], t[hit])

    # ---------------------------------------------------------------- boxes, planes
    def _cast_flat(self, o, d, cutoff, best) -> None:
        rot = self._flat_rot
        half = self._flat_half
        lp = np.einsum('bi,bij->bj', o - self._flat_xyz, rot)    # origin in each geom frame
        plane = self._flat_is_plane
        # a box is skipped when its nearest point lies CULL_SLACK beyond the cutoff (the
        # terrain's boxes span hundreds of metres: a bounding sphere would keep them all)
        outside = np.maximum(np.abs(lp) - half, 0.0)
        near = plane | (np.einsum('ij,ij->i', outside, outside) <=
                        (cutoff + CULL_SLACK) ** 2)
        # from outside, a ray enters a box only through a face the origin lies beyond (one
        # per axis), and a plane only through its front: one row per such face
        beyond = (np.abs(lp) > half) & (near & ~plane)[:, None]
        beyond[:, 2] |= plane & (lp[:, 2] > 0.0)
        inside = near & ~plane & ~beyond.any(axis=1)
        geom, axis = np.nonzero(beyond)
        if len(geom):
            i = axis
            j, k = (axis + 1) % 3, (axis + 2) % 3
            rows = np.arange(len(geom))
            bounds = np.where(plane[geom, None] & (half[geom] <= 0.0), np.inf, half[geom])
            # the rays' components along each face's normal and its two edges, (F, N)
            frame = rot[geom]
            vi = frame[rows, :, i] @ d.T
            vj = frame[rows, :, j] @ d.T
            vk = frame[rows, :, k] @ d.T
            pi = lp[geom, i][:, None]
            face = np.where(pi > 0.0, half[geom, i][:, None], -half[geom, i][:, None])
            face[plane[geom]] = 0.0
            with np.errstate(divide='ignore', invalid='ignore'):
                t = (face - pi) / vi
                ok = ((t >= 0.0)
                      & (np.abs(lp[geom, j][:, None] + t * vj) <= bounds[rows, j][:, None])
                      & (np.abs(lp[geom, k][:, None] + t * vk) <= bounds[rows, k][:, None]))
            np.minimum(best, np.where(ok, t, np.inf).min(axis=0), out=best)
        for g in np.flatnonzero(inside):
            np.minimum(best, _exit(lp[g], d @ rot[g], half[g]), out=best)


def _azimuth_pairs(d: np.ndarray, candidates: np.ndarray, rel: np.ndarray,
                   dist_xy: np.ndarray, radius: np.ndarray):
    """Return the (geom, ray) pairs whose azimuths meet (rays over each disc from above)."""
    g = candidates
    horiz = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    upright = horiz <= _VERTICAL * _VERTICAL
    inside = dist_xy[g] <= radius[g] * (1.0 + 1e-12)
    azimuth = np.arctan2(d[:, 1], d[:, 0])
    geoms, rays = [], []
    if upright.any() or inside.any():
        # rare: a ray straight up or down meets any disc; a disc around the origin any ray
        rest = np.flatnonzero(~upright)
        every = np.flatnonzero(upright)
        for gi, around in zip(g, inside):
            if around:
                geoms.append(np.full(len(rest), gi))
                rays.append(rest)
            geoms.append(np.full(len(every), gi))
            rays.append(every)
        g = g[~inside]
        order = rest[np.argsort(azimuth[rest], kind='stable')]
    else:
        order = np.argsort(azimuth, kind='stable')
    n = len(order)
    if len(g) and n:
        phi = azimuth[order]
        wrapped = np.concatenate([phi, phi + 2.0 * np.pi])     # two turns: no seam at +-pi
        centre = np.arctan2(rel[g, 1], rel[g, 0])
        half = np.arcsin(np.minimum(radius[g] / dist_xy[g], 1.0)) + 1e-9
        lo = centre - half
        lo += 2.0 * np.pi * (lo < phi[0])
        start = np.searchsorted(wrapped, lo, 'left')
        stop = np.searchsorted(wrapped, lo + 2.0 * half, 'right')
        count = np.minimum(stop - start, n)
        total = int(count.sum())
        if total:
            first = np.repeat(start - np.cumsum(count) + count, count)
            geoms.append(np.repeat(g, count))
            rays.append(order[(first + np.arange(total)) % n])
    if not geoms:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    return np.concatenate(geoms), np.concatenate(rays)


def _quadratic(a, b, c):
    """Solve as MuJoCo's ``ray_quad``: the least root >= 0 of a x^2 + 2 b x + c, or -1."""
    det = b * b - a * c
    ok = det >= 1e-15                     # mjMINVAL
    s = np.sqrt(np.where(ok, det, 0.0))
    with np.errstate(divide='ignore', invalid='ignore'):
        x0 = (-b - s) / a
        x1 = (-b + s) / a
    out = np.where(x0 >= 0.0, x0, np.where(x1 >= 0.0, x1, -1.0))
    return np.where(ok, out, -1.0)


def _round_hits(o, d, centre, r, half_h, is_cyl) -> np.ndarray:
    """Distance along each ray to its sphere or upright cylinder, -1 for a miss."""
    p = o - centre
    out = np.full(len(d), -1.0)
    sph = ~is_cyl
    if sph.any():
        ps, ds = p[sph], d[sph]
        out[sph] = _quadratic(np.einsum('ij,ij->i', ds, ds), np.einsum('ij,ij->i', ds, ps),
                              np.einsum('ij,ij->i', ps, ps) - r[sph] ** 2)
    if is_cyl.any():
        pc, dc, rc, hc = p[is_cyl], d[is_cyl], r[is_cyl], half_h[is_cyl]
        x = np.full(len(dc), -1.0)
        vz = dc[:, 2]
        with np.errstate(divide='ignore', invalid='ignore'):
            for side in (-1.0, 1.0):
                sol = (side * hc - pc[:, 2]) / vz
                px = pc[:, 0] + sol * dc[:, 0]
                py = pc[:, 1] + sol * dc[:, 1]
                ok = (vz != 0.0) & (sol >= 0.0) & (px * px + py * py <= rc * rc)
                x = np.where(ok & ((x < 0.0) | (sol < x)), sol, x)
        sol = _quadratic(dc[:, 0] ** 2 + dc[:, 1] ** 2,
                         dc[:, 0] * pc[:, 0] + dc[:, 1] * pc[:, 1],
                         pc[:, 0] ** 2 + pc[:, 1] ** 2 - rc * rc)
        ok = (sol >= 0.0) & (np.abs(pc[:, 2] + sol * vz) <= hc)
        out[is_cyl] = np.where(ok & ((x < 0.0) | (sol < x)), sol, x)
    return out


def _exit(p: np.ndarray, v: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Distance along each ray ``v`` (box frame) from ``p`` inside a box to where it leaves."""
    far = np.full(len(v), np.inf)
    with np.errstate(divide='ignore', invalid='ignore'):
        for i in range(3):
            t = np.where(v[:, i] > 0.0, h[i] - p[i], -h[i] - p[i]) / v[:, i]
            np.fmin(far, np.where(v[:, i] != 0.0, t, np.inf), out=far)
    return far


def scene_or_none(model, data, groups, exclude_body: int) -> Optional[StaticScene]:
    """Return the :class:`StaticScene`, or None where only ``mj_multiRay`` can cast."""
    try:
        return StaticScene(model, data, groups, exclude_body)
    except ValueError:
        return None
