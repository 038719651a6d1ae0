"""Hand-written reference for the robot's frames and its whole-body inverse kinematics.

Typed from docs/conventions.md ("The robot"), independent of derive/ and generated/:
numpy only, and the leg reference tests/reference/kinematics.py.

    body pose      (x, y, z, roll, pitch, yaw), R_body = Rz(yaw) @ Ry(pitch) @ Rx(roll)
    leg k's frame  origin mount_k in the body frame, turned by yaw_k about the body's z
    a foot         F_world = p + R_body (mount_k + Rz(yaw_k) F_leg)
so F_leg = Rz(yaw_k)^T (R_body^T (F_world - p) - mount_k), then the leg's exact
foot inverse and IK.
"""

from __future__ import annotations

import numpy as np

from tests.reference import kinematics as ref


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    o, i = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([i, o, o], -1), np.stack([o, c, -s], -1), np.stack([o, s, c], -1)], -2)


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    o, i = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, o, s], -1), np.stack([o, i, o], -1), np.stack([-s, o, c], -1)], -2)


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    o, i = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, o], -1), np.stack([s, c, o], -1), np.stack([o, o, i], -1)], -2)


def body_rotation(body):
    """(N, 3, 3) from body rows (x, y, z, roll, pitch, yaw)."""
    body = np.atleast_2d(body)
    return _rz(body[:, 5]) @ _ry(body[:, 4]) @ _rx(body[:, 3])


def foot_in_world(body, mount, yaw, foot_leg):
    """World foot centres (N, 3) of leg feet foot_leg (N, 3) given in the leg's frame."""
    body = np.atleast_2d(body)
    R = body_rotation(body)
    in_body = np.asarray(mount) + np.einsum("ij,nj->ni", _rz(np.asarray(float(yaw))), foot_leg)
    return body[:, :3] + np.einsum("nij,nj->ni", R, in_body)


def foot_in_leg(body, mount, yaw, foot_world):
    body = np.atleast_2d(body)
    R = body_rotation(body)
    in_body = np.einsum("nji,nj->ni", R, np.atleast_2d(foot_world) - body[:, :3]) - np.asarray(mount)
    return np.einsum("ji,nj->ni", _rz(np.asarray(float(yaw))), in_body)


def body_ik(legs, mounts, yaws, body, feet):
    """legs: four ref.Geometry; mounts (4, 3); yaws (4,); body (N, 6); feet (N, 12).
    Returns (x (N, 12), theta (N, 12), status (N, 4)) with the leg references' statuses
    (NaN where a leg fails)."""
    body, feet = np.atleast_2d(body), np.atleast_2d(feet)
    xs, ths, sts = [], [], []
    for k in range(4):
        F = foot_in_leg(body, mounts[k], yaws[k], feet[:, 3 * k: 3 * k + 3])
        x, st = ref.foot_ik(legs[k], F)
        th = ref.ik(legs[k], np.where(np.isfinite(x), x, 0.0))[0]
        th = np.where(np.isfinite(x), th, np.nan)
        xs.append(x)
        ths.append(th)
        sts.append(st)
    return np.concatenate(xs, axis=1), np.concatenate(ths, axis=1), np.stack(sts, axis=1)
