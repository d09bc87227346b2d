"""Radau collocation tables and the quadratures on them, shared by both transcriptions and by
the result post-processor: the points, the derivative / continuity / quadrature matrices, the
Lagrange basis at other points (for the re-check on a finer grid), the time grid and the
cumulative energy of a collocated rate."""

from __future__ import annotations

import casadi as ca
import numpy as np


def radau_tables(degree: int):
    """Radau collocation: points tau (with 0 first), derivative matrix C[j, r] = dL_j/dtau(tau_r),
    continuity D[j] = L_j(1), the cumulative quadrature A[r, j] = int_0^{tau_r} l_j over the d
    Radau points (for the cumulative energy), and the quadrature B of a function known at the d
    points: B[0] = 0, B[1:] = A[d - 1] = int_0^1 l_j (l_j the Lagrange basis on the d points).
    For d >= 2 that is int_0^1 L_j of the basis L_j on the d + 1 points, the form before (its
    weight of tau = 0 is zero); for d = 1 that basis gave 1/2 to each end and the energy, read at
    the one point only, came out halved (measured: a 15-degree traverse 0.576 MJ at degree 1
    against 1.151 MJ at degrees 2 to 4)."""
    tau = np.array([0.0] + list(ca.collocation_points(degree, "radau")))
    d = degree
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    B = np.zeros(d + 1)
    for j in range(d + 1):
        p = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = p(1.0)
        dp = np.polyder(p)
        for r in range(d + 1):
            C[j, r] = dp(tau[r])
        B[j] = np.polyint(p)(1.0)
    A = np.zeros((d, d))
    pts = tau[1:]
    for j in range(d):
        p = np.poly1d([1.0])
        for r in range(d):
            if r != j:
                p *= np.poly1d([1.0, -pts[r]]) / (pts[j] - pts[r])
        P = np.polyint(p)
        for r in range(d):
            A[r, j] = P(pts[r]) - P(0.0)
    B = np.concatenate([[0.0], A[d - 1]])
    return tau, C, D, B, A


def lagrange_matrix(tau_nodes, tau_eval):
    """M[e, j] = L_j(tau_eval[e]) for the Lagrange basis on tau_nodes."""
    M = np.ones((len(tau_eval), len(tau_nodes)))
    for j, tj in enumerate(tau_nodes):
        for r, tr in enumerate(tau_nodes):
            if r != j:
                M[:, j] *= (np.asarray(tau_eval) - tr) / (tj - tr)
    return M


def collocation_times(N, d, T, tau):
    """Times of the start node and of the d Radau points of each of N intervals over [0, T]."""
    return np.concatenate([[0.0], ((np.arange(N)[:, None] + tau[None, 1:]) * (T / N)).ravel()])


def cumulative_energy(rate, N, d, h, A, B):
    """Energy (J) integrated by the collocation quadrature from the energy rate at the start node
    and the N*d collocation points: (cumulative energy at those points, total)."""
    rc = rate[1:].reshape(N, d)
    cum = np.zeros(N * d + 1)
    e = 0.0
    for k in range(N):
        cum[1 + k * d: 1 + (k + 1) * d] = e + h * A @ rc[k]
        e += h * float(B[1:] @ rc[k])
    return cum, float(e)
