r"""The Coriolis matrix :math:`C(q, \dot q)` of paper Eq. (1) in the Christoffel form.

Its entries are :math:`C_{ij} = \sum_k \Gamma_{ijk} \dot q_k` with the Christoffel symbols
:math:`\Gamma_{ijk} = \tfrac12 (\partial_k M_{ij} + \partial_j M_{ik} - \partial_i M_{jk})`,
so that :math:`\dot M - 2C` is skew-symmetric. Because :math:`\Gamma` is linear in M, it is
the sum over links of the Christoffel matrices of each link's kinetic energy
:math:`\tfrac12 m |J_c \dot q|^2 + \tfrac12 \omega^T I_w \omega`, which are

.. math:: C = \sum_i m_i J_{c,i}^T \dot J_{c,i} + J_{\omega,i}^T I_{w,i} \dot J_{\omega,i}
          + J_{\omega,i}^T B_i J_{\omega,i}, \quad
          B_i = \tfrac12 \left( [\omega_i]_\times I_{w,i} - I_{w,i} [\omega_i]_\times
          - [I_{w,i} \omega_i]_\times \right),

with :math:`J_{c,i}` the Jacobian of link i's centre of mass and :math:`J_{\omega,i}` its
angular Jacobian, all in the root frame.

This is not a hot-path kernel (the controller's :math:`C \dot q` comes from Newton-Euler);
it allocates small arrays and returns a new one.

References
----------
.. [1] S. Echeandia and P. M. Wensing, "Numerical methods to compute the Coriolis matrix and
   Christoffel symbols for rigid-body systems", J. Comput. Nonlinear Dyn., 2021.
"""

from __future__ import annotations

import numpy as np

from bimanual._jit import compiled


@compiled
def _skew(v):
    r""":math:`[v]_\times`, the matrix with :math:`[v]_\times u = v \times u`."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@compiled
def _joint_axes_and_rates(rot, pos, dq):
    r"""Joint axes ``z`` (7, 3), their rates, origins' velocities and link angular velocities.

    Joint j turns about :math:`z_j` through :math:`o_j` (frame j); link i is moved by joints
    0..i, so :math:`\omega_i = \sum_{j \le i} z_j \dot q_j`,
    :math:`\dot z_j = \omega_{j-1} \times z_j` and
    :math:`\dot o_j = \sum_{l < j} z_l \times (o_j - o_l) \dot q_l`.
    """
    z = np.empty((7, 3))
    zdot = np.zeros((7, 3))
    odot = np.zeros((7, 3))
    omega = np.zeros((7, 3))
    w = np.zeros(3)
    for j in range(7):
        z[j] = rot[j][:, 2]
        zdot[j] = np.cross(w, z[j])
        for k in range(j):
            odot[j] += np.cross(z[k], pos[j] - pos[k]) * dq[k]
        w = w + z[j] * dq[j]
        omega[j] = w
    return z, zdot, odot, omega


@compiled
def coriolis_matrix(model, data, dq):
    r"""Christoffel-form Coriolis matrix :math:`C(q, \dot q)` (7, 7) of paper Eq. (1), new.

    At the state whose frames ``data.rot``, ``data.pos`` hold
    (:func:`bimanual.robot.dynamics.prepare`); reads nothing else of ``data``.
    """
    rot, pos = data.rot, data.pos
    z, zdot, odot, omega = _joint_axes_and_rates(rot, pos, dq)
    C = np.zeros((7, 7))
    for i in range(7):
        m = model.mass[i]
        R = rot[i + 1]
        p = pos[i + 1] + R @ model.com[i]
        Iw = R @ model.inertia[i] @ R.T
        pdot = np.zeros(3)
        for j in range(i + 1):
            pdot += np.cross(z[j], p - pos[j]) * dq[j]
        Jc = np.zeros((3, 7))
        Jc_dot = np.zeros((3, 7))
        Jw = np.zeros((3, 7))
        Jw_dot = np.zeros((3, 7))
        for j in range(i + 1):
            Jc[:, j] = np.cross(z[j], p - pos[j])
            Jc_dot[:, j] = np.cross(zdot[j], p - pos[j]) + np.cross(z[j], pdot - odot[j])
            Jw[:, j] = z[j]
            Jw_dot[:, j] = zdot[j]
        W = _skew(omega[i])
        B = 0.5 * (W @ Iw - Iw @ W - _skew(Iw @ omega[i]))
        C += m * (Jc.T @ Jc_dot) + Jw.T @ (Iw @ Jw_dot + B @ Jw)
    return C
