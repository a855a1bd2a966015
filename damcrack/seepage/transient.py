"""Transient seepage (report Eq. 4 with storage), implicit in time with an adaptive step.

Mixed-form Richards / confined storage, backward Euler, lumped (row-sum) mass m_i:

    r_i(H^{n+1}) + m_i [S_s,i (H_i^{n+1} - H_i^n) + theta_i(psi^{n+1}) - theta_i(psi^n)] / dt = 0,

with r the steady FE residual (``assembly``), S_s the specific storage [1/m] and theta the water
content: for the sharp model theta = theta_r + (n - theta_r) x a logistic curve centred on psi = 0
(so the free surface drains a specific yield n - theta_r), of width a quarter of at least the
vertical extent of the node's elements; for the variably saturated model the zone's retention
curve. The mixed form conserves water exactly (Celia et al. 1990).

Step control by step doubling: one step of dt against two of dt/2; the error estimate
e = max |H_dt - H_dt/2| over the nodes that are wet or within the storage band (heads of deeply
dry nodes carry no flow) is held below ``tolerance_m`` (the two-half-step solution is kept) and the
next step is dt * clip(0.9 sqrt(tol / e), 0.2, 4) (backward Euler's local error is O(dt^2)).
The seepage-face set is updated after each step as in the steady solver. Each step's water
balance (boundary inflow x dt against the change of stored water) is accumulated and reported.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConvergenceError
from .assembly import SHARP_MODELS, nodal_water_content
from .problem import SeepageProblem
from .solver import LinearSolver, _fixed_sets, _update_active, newton


@dataclass
class TransientResult:
    times: np.ndarray                # output times [s]
    heads: np.ndarray                # (n_out, n) heads at the output times
    inflow: np.ndarray               # (n_out,) boundary inflow [m^2/s] at the output times
    steps: int
    rejected_steps: int
    newton_iterations: int
    dt_history: list[float] = field(default_factory=list)
    water_balance_relative_error: float = 0.0
    seconds: float = 0.0


def _nodal(prob: SeepageProblem, values: np.ndarray) -> np.ndarray:
    """Area-weighted nodal average of an element field."""
    t, a = prob.pattern.triangles, prob.pattern.areas
    num = np.zeros(prob.n)
    den = np.zeros(prob.n)
    np.add.at(num, t.ravel(), np.repeat(values * a, 3))
    np.add.at(den, t.ravel(), np.repeat(a, 3))
    return num / den


class Storage:
    """Nodal storage properties and theta(psi) for the mixed form."""

    def __init__(self, prob: SeepageProblem):
        self.prob = prob
        self.mass = prob.pattern.lumped_mass()
        self.ss = _nodal(prob, prob.specific_storage)
        self.theta_s = _nodal(prob, prob.porosity)
        self.theta_r = _nodal(prob, prob.theta_r)
        self.alpha = _nodal(prob, prob.alpha)
        self.n_vg = _nodal(prob, prob.n_vg)
        # storage ramp of the sharp model: at least the vertical extent of the node's elements, so the
        # specific yield is released over a resolved band (a ramp thinner than an element makes
        # the lumped mixed form jump as a node crosses it; conservation is unaffected)
        zt = prob.mesh.points[prob.pattern.triangles, 1]
        self.delta = np.maximum(_nodal(prob, prob.delta), _nodal(prob, np.ptp(zt, axis=1)))
        # nodal model: that of the largest adjacent element
        t, a = prob.pattern.triangles, prob.pattern.areas
        order = np.lexsort((np.repeat(a, 3), t.ravel()))
        nodes = t.ravel()[order]
        last = np.r_[nodes[1:] != nodes[:-1], True]
        self.model = np.zeros(prob.n, np.int64)
        self.model[nodes[last]] = np.repeat(prob.model, 3)[order][last]

    def theta(self, head):
        psi = head - self.prob.elevation
        th, dth = nodal_water_content(head, self.prob.elevation, self.model, self.alpha, self.n_vg, self.delta,
                                      self.theta_s, self.theta_r)
        cut = np.isin(self.model, SHARP_MODELS)
        if np.any(cut):
            # sharp model: the specific yield is released through a logistic curve centred on
            # psi = 0 of width delta / 4. Unlike a ramp it has a (exponentially small) slope below
            # the surface, so a dry node that starts to receive water can store it in the Newton
            # linearisation instead of being predicted to jump metres.
            w = 0.25 * self.delta[cut]
            s = 0.5 * (1.0 + np.tanh(0.5 * psi[cut] / w))
            span = self.theta_s[cut] - self.theta_r[cut]
            th[cut] = self.theta_r[cut] + span * s
            dth[cut] = span * s * (1.0 - s) / w
        return th, dth

    def stored(self, head) -> float:
        """Water stored per unit width [m^2] (up to a constant): sum m_i (S_s H_i + theta_i)."""
        return float(np.sum(self.mass * (self.ss * head + self.theta(head)[0])))


def solve_transient(prob: SeepageProblem, duration: float, initial_head: np.ndarray, settings=None,
                    initial_step: float = 60.0, tolerance_m: float | None = 1e-3, output_times=(),
                    fixed_step: float | None = None, checkpoint: str | None = None,
                    progress: bool = False) -> TransientResult:
    """Integrate from ``initial_head`` over ``duration`` seconds (see module docstring).

    ``fixed_step`` disables the error control (convergence studies). ``checkpoint``: a .npz path
    written atomically every few steps; an existing one is resumed from.
    """
    from ..scenario import SeepageSettings

    settings = settings or SeepageSettings()
    t0 = time.perf_counter()
    # a wetting front entering dry soil needs a k_r ramp resolved by the mesh (at least one element
    # height), else the dry side has zero derivative and the front stalls node by node
    delta_steady = prob.delta.copy()
    cut = np.isin(prob.model, SHARP_MODELS)
    zt = prob.mesh.points[prob.pattern.triangles, 1]
    prob.delta[cut] = np.maximum(prob.delta[cut], np.ptp(zt, axis=1)[cut])
    try:
        return _integrate(prob, duration, initial_head, settings, initial_step, tolerance_m, output_times,
                          fixed_step, checkpoint, progress, t0)
    finally:
        prob.delta[:] = delta_steady


def _integrate(prob, duration, initial_head, settings, initial_step, tolerance_m, output_times, fixed_step,
               checkpoint, progress, t0):
    st = Storage(prob)
    linear = LinearSolver(settings.linear_solver)
    seep = prob.seepage_nodes
    z = prob.elevation
    outs = sorted(set([float(x) for x in output_times if 0 < x <= duration] + [duration]))
    t, head = 0.0, initial_head.astype(float).copy()
    dt = fixed_step or initial_step
    active = (head[seep] >= z[seep]) if len(seep) else np.zeros(0, bool)
    k_out, steps, rejected, its_total = 0, 0, 0, 0
    res_t, res_h, res_q, dts = [], [], [], []
    inflow_volume = 0.0
    stored0 = st.stored(head)
    ck = np.load(checkpoint) if checkpoint and os.path.exists(checkpoint) else None
    if ck is not None and ck["head"].shape != head.shape:  # a checkpoint of another mesh: start afresh
        ck = None
    if ck is not None:
        t, head, dt, active = float(ck["t"]), ck["head"], float(ck["dt"]), ck["active"].astype(bool)
        inflow_volume, stored0, k_out = float(ck["inflow_volume"]), float(ck["stored0"]), int(ck["k_out"])
        res_t, res_h, res_q = list(ck["out_t"]), list(ck["out_h"]), list(ck["out_q"])
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=duration, desc="transient", unit="s")
        bar.update(t)

    def step_error(h_a, h_b) -> float:
        # heads of deeply dry nodes carry no flow (residual conductivity) and are left out
        live = np.maximum(h_a, h_b) - z > -st.delta
        return float(np.abs(h_a - h_b)[live].max()) if live.any() else 0.0

    def boundary_inflow(r, act) -> float:
        nodes = np.concatenate([prob.fixed_nodes, seep[act]])
        return float(np.sum(r[nodes] + prob.nodal_inflow[nodes]))

    def step(h_start, dt_step, act):
        """One backward-Euler step with seepage-face updates; returns (head, residual, act, its, ok)."""
        th_old = st.theta(h_start)[0]
        storage = (st.mass * st.ss / dt_step, h_start,
                   lambda h: (*st.theta(h), th_old, st.mass / dt_step))
        h, its_sum = h_start.copy(), 0
        for _ in range(10):
            fixed, vals = _fixed_sets(prob, act)
            h, r, _, its, ok = newton(prob, h, fixed, vals, linear, settings.tolerance, settings.max_iterations,
                                      [], storage=storage)
            its_sum += its
            if not ok:
                return h, r, act, its_sum, False
            if not len(seep):
                break
            new = _update_active(prob, h, r, act)
            if np.array_equal(new, act):
                break
            act = new
        return h, r, act, its_sum, True

    while k_out < len(outs):
        target = outs[k_out]
        dt = min(dt, target - t)
        full = step(head, dt, active)
        if tolerance_m is None or fixed_step:
            cand, ok, err = full, full[4], 0.0
        else:
            half1 = step(head, 0.5 * dt, active)
            half2 = step(half1[0], 0.5 * dt, half1[2]) if half1[4] else half1
            ok = full[4] and half2[4]
            err = step_error(full[0], half2[0]) if ok else np.inf
            cand = half2
        its_total += full[3] + (0 if cand is full else cand[3])
        controlled = bool(tolerance_m) and not fixed_step
        if not ok or (controlled and err > tolerance_m):
            rejected += 1
            dt *= 0.25 if not ok else max(0.2, 0.9 * np.sqrt(tolerance_m / err))
            if dt < 1e-12 * duration:
                raise ConvergenceError(f"transient step collapsed at t = {t:.6g} s (last good time)", [err])
            continue
        h_new, r_new, active = cand[0], cand[1], cand[2]
        q_in = boundary_inflow(r_new, active)
        if cand is full:  # backward Euler: the end-of-step flux holds over the step
            inflow_volume += q_in * dt
        else:
            inflow_volume += 0.5 * dt * (boundary_inflow(half1[1], half1[2]) + q_in)
        t += dt
        head = h_new
        steps += 1
        dts.append(dt)
        if bar is not None:
            bar.update(dt)
        if abs(t - target) <= 1e-9 * max(duration, 1.0):
            t = target
            res_t.append(t)
            res_h.append(head.copy())
            res_q.append(q_in)
            k_out += 1
        if controlled:
            dt *= min(4.0, max(0.2, 0.9 * np.sqrt(tolerance_m / max(err, 1e-300))))
        if checkpoint and steps % 10 == 0:
            from ..io import atomic_write

            atomic_write(checkpoint, lambda tmp: np.savez(
                tmp, t=t, head=head, dt=dt, active=active, inflow_volume=inflow_volume,
                stored0=stored0, k_out=k_out, out_t=np.array(res_t), out_h=np.array(res_h) if res_h else np.zeros((0, prob.n)),
                out_q=np.array(res_q)))
    if bar is not None:
        bar.close()
    change = st.stored(head) - stored0
    wb = abs(inflow_volume - change) / max(abs(inflow_volume), abs(change), 1e-300)
    return TransientResult(np.array(res_t), np.array(res_h), np.array(res_q), steps, rejected, its_total, dts, wb,
                           time.perf_counter() - t0)
