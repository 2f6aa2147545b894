"""A set of uniaxial accelerometer axes fixed to the body, and their measurement matrix.

Each axis has seven parameters rho_i = [kappa, b, gamma, beta, x, y, z] (ch. 2.2.1.2):
gain kappa (reading units per m/s^2, LSB per m/s^2 for a digital part), bias b (reading
units), azimuth gamma and elevation beta of its sensitive direction

    zeta = [cos g cos b, sin g cos b, -sin b]        (2.44)

(beta > 0 points up, against body z), and its position r = [x, y, z] (m) about the
reference point. Its reading is

    z_i = kappa_i zeta_i . (a_i - g_b) + b_i = c_i . x_f + b_i        (2.43)-(2.47)

with c_i = kappa_i zeta_i^T H_i (2.46), x_f the specific-force state vector
(kinematics.specific_state) and C = [c_1; ...; c_n] (2.47). A triaxial chip is three
axes at one position along the columns of its mounting rotation (:meth:`SensorArray.from_chips`).
"""

from dataclasses import dataclass, field

import numpy as np

from bioflight.models.accel.kinematics import point_matrix

__all__ = ["SensorArray", "direction", "angles_of"]


def direction(azimuth, elevation):
    """zeta of (2.44), shape (..., 3)."""
    azimuth, elevation = np.asarray(azimuth, dtype=float), np.asarray(elevation, dtype=float)
    return np.stack([np.cos(azimuth) * np.cos(elevation), np.sin(azimuth) * np.cos(elevation), -np.sin(elevation)],
                    -1)


def angles_of(zeta):
    """(azimuth, elevation) of direction vectors (..., 3) (normalised first)."""
    zeta = np.asarray(zeta, dtype=float)
    zeta = zeta / np.linalg.norm(zeta, axis=-1, keepdims=True)
    return np.arctan2(zeta[..., 1], zeta[..., 0]), -np.arcsin(np.clip(zeta[..., 2], -1.0, 1.0))


@dataclass
class SensorArray:
    """n uniaxial axes: arrays ``kappa``, ``bias``, ``azimuth``, ``elevation`` (n,), ``positions`` (n, 3)."""
    kappa: np.ndarray
    bias: np.ndarray
    azimuth: np.ndarray
    elevation: np.ndarray
    positions: np.ndarray
    labels: tuple = field(default=None)

    def __post_init__(self):
        self.kappa, self.bias, self.azimuth, self.elevation = (np.atleast_1d(np.asarray(v, dtype=float)) for v in
                                                               (self.kappa, self.bias, self.azimuth, self.elevation))
        self.positions = np.atleast_2d(np.asarray(self.positions, dtype=float))
        n = len(self.kappa)
        if not (len(self.bias) == len(self.azimuth) == len(self.elevation) == len(self.positions) == n) \
                or self.positions.shape[1] != 3:
            raise ValueError("sensor array: kappa, bias, azimuth, elevation need one entry and positions one "
                             f"row of three per axis (got {n} gains and positions of shape {self.positions.shape})")
        if self.labels is None:
            self.labels = tuple(f"z{i + 1:02d}" for i in range(n))
        self.labels = tuple(self.labels)

    @classmethod
    def from_chips(cls, positions, rotations, kappa=1.0, bias=0.0):
        """Triaxial chips: chip k at ``positions[k]`` with its x, y, z axes along the columns
        of ``rotations[k]`` (body from chip). Axes are ordered chip by chip, x, y, z."""
        positions = np.atleast_2d(np.asarray(positions, dtype=float))
        rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
        zeta = np.swapaxes(rotations, 1, 2).reshape(-1, 3)          # rows: the chip's axes in body frame
        az, el = angles_of(zeta)
        n = len(zeta)
        return cls(np.broadcast_to(kappa, (n,)).copy(), np.broadcast_to(bias, (n,)).copy(), az, el,
                   np.repeat(positions, 3, axis=0))

    @property
    def n(self):
        return len(self.kappa)

    def directions(self):
        """zeta_i of every axis, (n, 3)."""
        return direction(self.azimuth, self.elevation)

    def gain_directions(self):
        """kappa_i zeta_i, (n, 3): the reading per m/s^2 of specific force at the axis."""
        return self.kappa[:, None] * self.directions()

    def measurement_matrix(self):
        """C of (2.47), (n, 12): rows kappa_i zeta_i^T H_i (2.46)."""
        return np.einsum("ni,nij->nj", self.gain_directions(), point_matrix(self.positions))

    def readings(self, x_specific):
        """Noise-free readings z = C x_f + b (2.47) for specific-force states (..., 12): (..., n)."""
        return np.asarray(x_specific, dtype=float) @ self.measurement_matrix().T + self.bias

    def subset(self, index):
        """The axes at ``index`` (an index array or mask), as a new array."""
        index = np.asarray(index)
        return SensorArray(self.kappa[index], self.bias[index], self.azimuth[index], self.elevation[index],
                           self.positions[index], tuple(np.asarray(self.labels, dtype=object)[index]))

    def parameters(self):
        """rho of every axis as an (n, 7) array [kappa, b, gamma, beta, x, y, z]."""
        return np.column_stack([self.kappa, self.bias, self.azimuth, self.elevation, self.positions])

    @classmethod
    def from_parameters(cls, rho, labels=None):
        rho = np.atleast_2d(np.asarray(rho, dtype=float))
        return cls(rho[:, 0], rho[:, 1], rho[:, 2], rho[:, 3], rho[:, 4:7], labels)
