"""A linear spring between two masses: its force law for the transcription, and its
two-phase jump written out by hand (the closed form the design NLPs are checked against)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
from scipy.optimize import brentq


class LinearSpring:
    """F = k (h0 - h): the ideal linear spring, as a force law for the transcription."""

    stiffness = 40.0

    def __init__(self, geometry, crease):
        self.full = geometry.N * geometry.d
        self.rest = self.full * ca.sin(crease.theta_M0)

    def force_times_cos_at(self, theta):
        return self.stiffness * (self.rest - self.full * ca.sin(theta)) * ca.cos(theta)


class ClosedFormJump:
    """The two-phase jump of masses m1, m2 on a linear spring, written out by hand.

    Pre-jump: y2 = y2_eq - (u0 - m2 g / k) cos(w2 t). Lift-off where k (h0 - y2) = -m1 g.
    Flight: the centre of mass is ballistic, h = h0 + A cos(w t) + B sin(w t) with
    w^2 = k / mu, and landing is the first root of y1 = y_com - m2 h / M after lift-off.
    """

    def __init__(self, k, m1, m2, g, h0, u0):
        self.k, self.m1, self.m2, self.g, self.h0, self.u0 = k, m1, m2, g, h0, u0
        M = m1 + m2
        self.w2 = math.sqrt(k / m2)
        amplitude = u0 - m2 * g / k
        self.y2_eq = h0 - m2 * g / k
        self.amplitude = amplitude
        self.t_lo = math.acos(-(m1 + m2) * g / k / amplitude) / self.w2
        self.v2_lo = amplitude * self.w2 * math.sin(self.w2 * self.t_lo)
        self.h_lo = h0 + m1 * g / k
        self.w = math.sqrt(k * M / (m1 * m2))
        self.A, self.B = m1 * g / k, self.v2_lo / self.w
        self.M = M
        tau = np.linspace(1e-4, 3.0, 300_001)
        y1 = self.y1(tau)
        first = np.argmax(y1 < 0)
        self.airtime = brentq(self.y1, tau[first - 1], tau[first], xtol=1e-15)
        apex = np.argmax(y1[:first])
        self.apex = tau[apex]

    def h(self, tau):
        return self.h0 + self.A * np.cos(self.w * tau) + self.B * np.sin(self.w * tau)

    def hdot(self, tau):
        return self.w * (-self.A * np.sin(self.w * tau) + self.B * np.cos(self.w * tau))

    def y1(self, tau):
        com = self.m2 * self.h_lo / self.M + self.m2 * self.v2_lo / self.M * tau
        return com - 0.5 * self.g * tau**2 - self.m2 * self.h(tau) / self.M

    # The interface of JumpResult that guess_from_simulation uses:
    @property
    def liftoff_time_s(self):
        return self.t_lo

    @property
    def clearance_time_s(self):
        return self.t_lo + self.apex

    @property
    def landing_time_s(self):
        return self.t_lo + self.airtime

    def states_at(self, times, interpolate=False):
        # exact at any time: ``interpolate`` (a simulated result's cheap mode) changes nothing
        times = np.asarray(times, dtype=float)
        pre = times <= self.t_lo
        tau = np.where(pre, 0.0, times - self.t_lo)
        y2_pre = self.y2_eq - self.amplitude * np.cos(self.w2 * times)
        v2_pre = self.amplitude * self.w2 * np.sin(self.w2 * times)
        y1_fl = self.y1(tau)
        v_com = self.m2 * self.v2_lo / self.M - self.g * tau
        v1_fl = v_com - self.m2 * self.hdot(tau) / self.M
        return {
            "y1_m": np.where(pre, 0.0, y1_fl),
            "v1_m_s": np.where(pre, 0.0, v1_fl),
            "y2_m": np.where(pre, y2_pre, y1_fl + self.h(tau)),
            "v2_m_s": np.where(pre, v2_pre, v1_fl + self.hdot(tau)),
        }
