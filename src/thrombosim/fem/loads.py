"""Consistent nodal forces of surface tractions on 6-node triangles.

The suction is applied as a fixed-direction force (a follower pressure diverges for soft
clots): the total force F is spread over the proximal face as a uniform traction
F / A_h, and a torque T as the elastic torsion shear traction tau = T r / J_h, where A_h
and J_h are the area and polar moment of the meshed (polygonal) face, so that the nodal
forces add up to F and T exactly. Nodal forces are the consistent ones,
f_a = integral of N_a t dA, by a degree-4 rule (exact for the quadratic shape functions
times a linear traction).
"""

from __future__ import annotations

import numpy as np

# Strang & Fix 6-point rule on the unit triangle (degree 4), weights summing to 1.
_A, _B = 0.445948490915965, 0.091576213509771
_WA, _WB = 0.223381589678011, 0.109951743655322
_QP = np.array([[_A, _A], [1 - 2 * _A, _A], [_A, 1 - 2 * _A],
                [_B, _B], [1 - 2 * _B, _B], [_B, 1 - 2 * _B]])
_QW = np.array([_WA] * 3 + [_WB] * 3)


def t6_shape(points: np.ndarray) -> np.ndarray:
    """Shape functions of the 6-node triangle (corners 0-2, mid-sides 01, 12, 20).

    Parameters
    ----------
    points : ndarray, shape (q, 2)
        Natural coordinates (s, t), area coordinates (1 - s - t, s, t).

    Returns
    -------
    ndarray, shape (q, 6)
    """
    s, t = points[:, 0], points[:, 1]
    u = 1 - s - t
    return np.stack([u * (2 * u - 1), s * (2 * s - 1), t * (2 * t - 1),
                     4 * u * s, 4 * s * t, 4 * t * u], axis=1)


def _quadrature(coords: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points [m], weights [m^2] and shape values of faces (flat, from their corners)."""
    c = coords[:, :3]
    area = 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1)
    lam = np.column_stack([1 - _QP.sum(axis=1), _QP])  # (q, 3)
    x = np.einsum("qa,kai->kqi", lam, c)
    w = area[:, None] * _QW[None, :]
    return x, w, t6_shape(_QP)


def face_area_and_polar_moment(coords: np.ndarray, axis_point: np.ndarray) -> tuple[float, float]:
    """Area [m^2] and polar moment about the x axis through ``axis_point`` [m^4] of faces.

    Parameters
    ----------
    coords : ndarray, shape (k, 6, 3)
        Node coordinates of the face triangles [m].
    axis_point : ndarray, shape (3,)
        A point of the torsion axis (parallel to x) [m].
    """
    x, w, _ = _quadrature(coords)
    r2 = (x[..., 1] - axis_point[1]) ** 2 + (x[..., 2] - axis_point[2]) ** 2
    return float(w.sum()), float((w * r2).sum())


def axial_force_and_torque_loads(coords: np.ndarray, node_ids: np.ndarray, force: float,
                                 torque: float, axis_point: np.ndarray) -> tuple[np.ndarray,
                                                                                np.ndarray]:
    """Nodal forces of a uniform axial traction and a torsion shear traction on a face.

    Parameters
    ----------
    coords : ndarray, shape (k, 6, 3)
        Coordinates of the face's 6-node triangles [m] (flat, normal along x).
    node_ids : ndarray of int, shape (k, 6)
        Node index of each triangle node.
    force : float
        Total force along +x [N].
    torque : float
        Torque about +x through ``axis_point`` [N m].
    axis_point : ndarray, shape (3,)
        Point on the axis [m].

    Returns
    -------
    nodes : ndarray of int, shape (p,)
        Loaded node indices (sorted, unique).
    forces : ndarray, shape (p, 3)
        Nodal forces [N]; their sum is (force, 0, 0) and their moment about the axis is
        ``torque`` (to rounding).
    """
    x, w, N = _quadrature(coords)
    area, polar = face_area_and_polar_moment(coords, axis_point)
    y = x[..., 1] - axis_point[1]
    z = x[..., 2] - axis_point[2]
    trac = np.zeros(x.shape)
    trac[..., 0] = force / area
    trac[..., 1] = -torque / polar * z
    trac[..., 2] = torque / polar * y
    f_local = np.einsum("kq,qa,kqi->kai", w, N, trac)  # (k, 6, 3)
    nodes, inverse = np.unique(node_ids.ravel(), return_inverse=True)
    forces = np.zeros((len(nodes), 3))
    np.add.at(forces, inverse, f_local.reshape(-1, 3))
    return nodes, forces
