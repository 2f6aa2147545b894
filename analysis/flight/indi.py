"""Beyond the dissertation: FAFB as a gain sweep with the loop delay of ch. 4.2.2.2
and the accelerometer array's noise, the (gamma, delay) region where it helps, INDI beside it on the same
plant and disturbances, and the disk margins of the four loops at the actuator input.

Assumptions, each a named constant:

* the disturbance: a d_i impulse scaled so that the nominal loop's roll peak is table 4.4's 29.4 deg
  (:data:`MP_FLIGHT_DEG`), and the 0.5 s, 1 m/s gust of analysis/flight/fafb.py; peak and 2-norm (4.64)
  over T_END = 10 s, the same definitions as its ``reductions``;
* the noise: the acceleration estimate's sd from the accelerometer work's bound
  (analysis/accel/board_design.py ``candidates``: the daughterboard's remote pods, ADXL335 through its
  50 Hz RC, and the dissertation's eight ADXL345s at 100 Hz output rate), white noise through one
  50 Hz pole (:data:`bioflight.models.flight.indi.NOISE_HZ`), the vdot and pdot errors independent.
  The estimate's lateral acceleration sd is the ay row of the same bound (force over mass: no mass
  needed). The nominal loop reads no accelerometer and carries none of it; the gyro's noise, common
  to all four loops, is left out;
* "helps" (:data:`NOISE_SIGMAS`): stable, and the impulse's roll peak plus three standard deviations
  of the roll angle the acceleration noise causes stays below the nominal peak -- the peak a flight
  would show, allowing for the noise the feedback adds. "worse": stable but the peak is not reduced;
  "noise outweighs": the peak is reduced but not by three noise sd;
* the delay sits in the accelerometer path only (and INDI's modelled actuator feedback, synchronised);
  the attitude law's own sampling is not modelled (as in analysis/flight/fafb.py).

Routes: stability by the Pade closed loop's eigenvalues and by the exact delay in the frequency domain
(:func:`bioflight.models.flight.indi.delay_margin`); the noise's roll rms by the Lyapunov equation, by
quadrature of |G|^2 and by a seeded simulation of the exactly discretised loop; the loop at the actuator
input cut (python-control's ``disk_margins`` of L) and from the closed loop's input sensitivity."""

from dataclasses import dataclass, field

import control as ct
import numpy as np
from scipy import linalg, signal

from bioflight.analysis.flight import fafb as fafb_study
from bioflight.analysis.flight.fafb import DELAYS_S, FILTER_HZ, GUST_S, T_END, percent_reduction
from bioflight.analysis.tools.checks import absolute_check, bound_check, relative_check
from bioflight.models.flight import fafb, indi, lti, roll
from bioflight.models.flight import lateral as lat

__all__ = ["GAINS", "REGION_TAUS", "CONDITIONS", "LOOPS", "MP_FLIGHT_DEG", "NOISE_SIGMAS", "NOISE_SOURCES",
           "CODES", "IndiStudy", "noise_figures", "intensity", "noise_variances", "noise_quadrature",
           "noise_simulation", "disk_two_ways", "gain_boundary_exact", "reductions", "indi_study", "indi_checks"]

#: the sweep: gamma off the design value 1 itself (with a pure delay the loop is neutral there)
GAINS = np.round(np.arange(0.05, 2.0, 0.1), 2)
REGION_TAUS = (0.0, 0.004, 0.008) + DELAYS_S
#: the loops of the comparison at unit gain, and the (delay, filter) conditions
LOOPS = ("nominal", "static", "fafb", "indi")
CONDITIONS = ((0.0, None), (0.0, FILTER_HZ), (0.012, FILTER_HZ), (0.016, None), (0.016, FILTER_HZ),
              (0.020, FILTER_HZ))
#: table 4.4: the flights' nominal roll peak after the actuator impulse
MP_FLIGHT_DEG = 29.4
NOISE_SIGMAS = 3.0
#: label -> the accelerometer work's candidate (analysis/accel/board_design.py)
NOISE_SOURCES = {"daughterboard": "pods", "dissertation": "dissertation"}
#: the array the "helps" criterion uses: the flights' own
PRIMARY = "dissertation"
CODES = {0: "unstable", 1: "worse", 2: "noise outweighs", 3: "helps"}
#: frequency grids: the exact-delay crossings, the disk margins, the noise quadrature
OMEGA_DELAY = np.logspace(-3, 5, 3000)
OMEGA_DISK = np.logspace(-2, 4, 3000)
OMEGA_REGION = np.logspace(-2, 4, 1500)
OMEGA_NOISE = np.logspace(-5, 5, 40000)
#: the simulated noise: step (exact discretisation: any step is exact), length, seed
SIM_DT, SIM_STEPS, SIM_SEED = 0.002, 400_000, 20150411
#: tolerances: two constructions of one linear system (rounding only); the exact-delay boundary against
#: a 24-step bisection of the Pade loop (3 / 2^24 in gamma, Pade(6)'s phase error < 1e-5 rad at the
#: crossing); the quadrature (grid 40000 points, tails below 1e-5 of the total)
SAME, BOUNDARY_REL, QUAD_REL, SIM_SE = 1e-9, 1e-3, 1e-4, 4.0
#: the Pade(6) is trusted to w tau = 4 (phase error below 1e-5 rad)
PADE_WT = 4.0
#: where the "stable at long delay" check looks (INDI synchronised, unit gain)
LONG_DELAYS = (0.05, 0.2)


@dataclass
class IndiStudy:
    model: object
    k: float
    noise: dict                  # source -> (sd vdot (m/s^2), sd pdot (rad/s^2))
    scale: float                 # d_i impulse (counts s) giving the nominal peak of table 4.4
    mp_nominal: float            # rad, scaled
    gains: np.ndarray
    taus: tuple
    region: dict                 # filtered -> {code, mp, var_v, var_p, alpha, budget} arrays (tau x gamma)
    tau_max: dict                # filtered -> exact-delay margin per gamma (s; inf, 0)
    sup_gain: dict               # filtered -> sup |G(jw)| of the delay channel per gamma
    boundary: dict               # tau -> {"pade": gamma, "exact": gamma} with the 50 Hz pole
    compare: dict                # (loop, tau, filter) -> row
    routes: dict                 # name -> largest relative difference of two constructions
    limit: dict                  # gamma -> FAFB(gamma) vs the inversion
    indi: dict                   # INDI's boundaries and impulse numbers
    noise_check: dict            # the three noise routes at one loop
    disk: dict = field(default_factory=dict)     # (loop, tau, filter) -> {"cut": alpha or None, "rd": alpha, ...}


def noise_figures():
    """{source: (sd of the vdot estimate, sd of the pdot estimate)} from the accelerometer work's bound."""
    from bioflight.analysis.accel.board_design import candidates
    found = {c.name: c for c in candidates()}
    return {label: (found[name].sd["ay"], found[name].sd["pdot"]) for label, name in NOISE_SOURCES.items()}


def intensity(sd, hz=indi.NOISE_HZ):
    """The intensity q of white noise (E w(t) w(t') = q delta(t - t')) whose output through one pole
    w/(s + w) has this sd: sd^2 = q w / 2."""
    return 2.0 * sd ** 2 / (2 * np.pi * hz)


#: the grid on which two constructions of one closed loop are compared
OMEGA_ROUTES = np.logspace(-2, 3, 300)


def _rel(a, b, omega=OMEGA_ROUTES):
    ha, hb = indi.response(a, omega), indi.response(b, omega)
    return float(np.max(np.abs(ha - hb)) / np.max(np.abs(hb)))


def _noise_part(full, output="phi"):
    """(A, B_w, c) of a ``full`` closed loop from (w_v, w_p) to ``output``, the position state removed
    (nothing depends on it: its column of A is zero and the roll angle does not read it)."""
    i = indi.OUTPUTS.index(output) if output in indi.OUTPUTS else len(indi.OUTPUTS)
    keep = [j for j in range(full.nstates) if j != 3]
    assert np.allclose(full.A[:, 3], 0.0) and abs(full.C[i, 3]) == 0.0
    a, b, c = full.A[np.ix_(keep, keep)], full.B[keep][:, 4:6], full.C[i, keep]
    _, (sc, _) = linalg.matrix_balance(a, permute=False, separate=True)    # a diagonal similarity
    return a * sc[None, :] / sc[:, None], b / sc[:, None], c * sc


def noise_variances(full, output="phi"):
    """Variance of ``output`` per unit intensity of w_v and of w_p (Lyapunov: A P + P A^T + b b^T = 0)."""
    a, bw, c = _noise_part(full, output)
    out = []
    for j in range(2):
        p = linalg.solve_continuous_lyapunov(a, -np.outer(bw[:, j], bw[:, j]))
        out.append(float(c @ p @ c))
    return tuple(out)


def noise_quadrature(full, q, output="phi", omega=OMEGA_NOISE):
    """The same variance by (1/pi) int_0^inf |G(jw)|^2 q dw, trapezoid in log w, the segment below the
    grid taken flat at |G(j w_min)|^2."""
    a, bw, c = _noise_part(full, output)
    s = 1j * omega
    total = 0.0
    for j in range(2):
        x = np.linalg.solve(s[:, None, None] * np.eye(len(a)) - a[None], np.broadcast_to(bw[:, j], (len(s), len(a)))
                            [..., None])[..., 0]
        g2 = np.abs(x @ c) ** 2
        total += q[j] / np.pi * (np.trapezoid(g2 * omega, np.log(omega)) + g2[0] * omega[0])
    return float(total)


def noise_simulation(full, q, output="phi", dt=SIM_DT, steps=SIM_STEPS, seed=SIM_SEED):
    """A seeded simulation of the loop driven by the white noise, discretised exactly (Van Loan: the
    sampled process has the continuous covariance at any step), started from its stationary
    covariance. Returns (sample variance, the exact variance, its standard error for ``steps`` samples
    of a Gaussian process: Var = (2/N) sum_k C(k)^2, C(k) = c Phi^k P c^T)."""
    a, bw, c = _noise_part(full, output)
    n = len(a)
    w = bw @ np.diag(q) @ bw.T
    e = linalg.expm(np.block([[-a, w], [np.zeros((n, n)), a.T]]) * dt)
    phi = e[n:, n:].T
    qd = phi @ e[:n, n:]
    qd = (qd + qd.T) / 2
    p = linalg.solve_continuous_lyapunov(a, -w)
    lam, v = np.linalg.eig(phi)
    vi = np.linalg.inv(v)
    rng = np.random.default_rng(seed)

    def root(m):
        # the principal square root U sqrt(D) U^T: unique for a covariance, so the seeded draws do not
        # depend on the signs or the basis LAPACK gives the eigenvectors (U sqrt(D) alone would)
        d, u = np.linalg.eigh((m + m.T) / 2)
        return (u * np.sqrt(np.clip(d, 0.0, None))) @ u.T
    z0 = vi @ (root(p) @ rng.standard_normal(n))
    drive = vi @ (root(qd) @ rng.standard_normal((n, steps)))
    z = np.empty((n, steps), dtype=complex)
    for i in range(n):
        z[i] = signal.lfilter([1.0], [1.0, -lam[i]], drive[i], zi=[lam[i] * z0[i]])[0]
    y = np.real((c @ v) @ z)
    exact = float(c @ p @ c)
    alpha = (c @ v) * (vi @ p @ c)
    ll = np.outer(lam, lam)
    tail = np.real(np.sum(np.outer(alpha, alpha) * ll / (1.0 - ll)))
    se = np.sqrt(2.0 / steps * (exact ** 2 + 2.0 * tail))
    return float(np.mean(y ** 2)), exact, float(se)


def _disk_from_alpha(alpha):
    """Balanced disk (skew 0): gain margin (dB) and phase margin (deg) of alpha."""
    if alpha >= 2.0:
        return np.inf, 90.0
    return float(20 * np.log10((2 + alpha) / (2 - alpha))), float(np.degrees(2 * np.arctan(alpha / 2)))


def _alpha_rd(full, omega=OMEGA_DISK, worst=False):
    """The balanced disk margin 1/max|S_u - 1/2| from a ``full`` closed loop (and where it is worst)."""
    dev = np.abs(indi.response(indi.input_sensitivity(full), omega)[:, 0, 0] - 0.5)
    i = int(np.argmax(dev))
    return (float(1.0 / dev[i]), float(omega[i])) if worst else float(1.0 / dev[i])


def disk_two_ways(model, law, gain, tau, filter_hz, omega=OMEGA_DISK, builder=None):
    """The balanced disk margin at the actuator input, {'cut', 'how', 'rd', 'exact', 'w', 'dgm', 'dpm',
    'stable'}: 'cut' is python-control's ``disk_margins`` of L with the loop cut there (state space), or
    where the state space does not exist 1/max|1/(1 + L) - 1/2| of L from the cut's frequency
    responses ('how' says which; None for INDI with no delay and no filter, whose L is infinite);
    'rd' is 1/max|S_u - 1/2| with S_u the closed loop's response to d_i (return difference), worst
    at 'w'; 'exact' the same as 'cut' with the exact delay e^(-j w tau) in place of the Pade's."""
    build = builder or indi.closed_loop
    full = build(model, law, gain, tau, filter_hz, full=True)
    rd, w = _alpha_rd(full, omega, worst=True)

    def alpha(lresp):
        return float(1.0 / np.max(np.abs(1.0 / (1.0 + lresp) - 0.5)))
    loop = indi.plant_input_loop(model, law, gain, tau, filter_hz)
    if loop is not None:
        cut, how = float(ct.disk_margins(loop, omega)[0]), "state space"
    elif tau > 0:
        cut, how = alpha(indi.plant_input_response(model, law, gain, tau, filter_hz, omega)), "frequency response"
    else:
        cut, how = None, None
    exact = alpha(indi.plant_input_response(model, law, gain, tau, filter_hz, omega, exact=True)) if tau > 0 else cut
    dgm, dpm = _disk_from_alpha(rd)
    return {"cut": cut, "how": how, "rd": rd, "exact": exact, "w": w, "dgm": dgm, "dpm": dpm,
            "stable": indi.stable(full)}


def _metrics(x, t):
    return float(np.max(np.abs(x))), float(np.sqrt(np.trapezoid(x ** 2, t)))


def _phi_impulse(sys4, t):
    """Roll angle after a unit d_i impulse (phi does not read d_i directly: D = 0)."""
    one = ct.ss(sys4.A, sys4.B[:, 1:2], sys4.C[2:3], sys4.D[2:3, 1:2])
    return lti.impulse(one, t)[0]


def _gust(sys4, t):
    u = np.zeros((4, len(t)))
    u[2] = np.where(t < GUST_S, 1.0, 0.0)
    return lti.response(sys4, t, u)[3]


def gain_boundary_exact(model, tau, filter_hz, lo=1.0, hi=2.0, steps=20, omega=OMEGA_DELAY):
    """The largest stable FAFB gamma with the exact delay: bisection on tau_max(gamma) > tau."""
    for _ in range(steps):
        mid = (lo + hi) / 2
        if indi.delay_margin(indi.delay_channel(model, "fafb", mid, filter_hz), omega) > tau:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def _bisect(stable, lo, hi, steps=24):
    """The boundary of ``stable(x)`` between a stable lo and an unstable hi."""
    for _ in range(steps):
        mid = (lo + hi) / 2
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def _classify(mp, sd_phi, mp_nominal):
    """CODES for a stable loop: 1 the peak not reduced, 2 reduced but not by NOISE_SIGMAS noise sd, 3 helps."""
    if mp >= mp_nominal:
        return 1
    return 3 if mp + NOISE_SIGMAS * sd_phi < mp_nominal else 2


def _four(full):
    """The (phi_r, d_i, d_v, d_p) -> (v, p, phi, y) part of a ``full`` closed loop."""
    return ct.ss(full.A, full.B[:, :4], full.C[:4], full.D[:4, :4])


def _region(model, build, gains, taus, scale, q):
    """{filtered: {code, mp, var_v, var_p, alpha, budget}} over (tau, gamma) for FAFB; var_* per unit
    intensity, alpha the disk margin at the actuator input (return-difference route), budget the multiple
    of the noise at which the point would stop helping."""
    t = np.linspace(0.0, T_END, 5001)
    out = {}
    for filtered in (False, True):
        hz = FILTER_HZ if filtered else None
        shape = (len(taus), len(gains))
        code = np.zeros(shape, int)
        mp, var_v, var_p, alpha = (np.full(shape, np.nan) for _ in range(4))
        for i, tau in enumerate(taus):
            for j, g in enumerate(gains):
                full = build(model, "fafb", float(g), tau, hz, full=True)
                if not indi.stable(full):
                    continue
                mp[i, j] = scale * _metrics(_phi_impulse(_four(full), t), t)[0]
                var_v[i, j], var_p[i, j] = noise_variances(full)
                alpha[i, j] = _alpha_rd(full, OMEGA_REGION)
                code[i, j] = _classify(mp[i, j], np.sqrt(q[0] * var_v[i, j] + q[1] * var_p[i, j]),
                                       np.radians(MP_FLIGHT_DEG))
        sd = np.sqrt(q[0] * var_v + q[1] * var_p)
        out[filtered] = {"code": code, "mp": mp, "var_v": var_v, "var_p": var_p, "alpha": alpha,
                         "budget": (np.radians(MP_FLIGHT_DEG) - mp) / (NOISE_SIGMAS * sd)}
    return out


def _runs(conditions):
    """The comparison's (law, tau, filter): the nominal loop once (it reads no accelerometer)."""
    return [("nominal", 0.0, None)] + [(law, tau, hz) for law in LOOPS[1:] for tau, hz in conditions]


def _compare(model, build, conditions, scale, noise, builder):
    t = np.linspace(0.0, T_END, 5001)
    compare, disk = {}, {}
    for law, tau, hz in _runs(conditions):
        full = build(model, law, 1.0, tau, hz, full=True)
        row = {"stable": indi.stable(full), "t": t}
        if row["stable"]:
            sys4 = _four(full)
            row["phi"] = scale * _phi_impulse(sys4, t)
            row["impulse"] = _metrics(row["phi"], t)
            row["gust_y"] = _gust(sys4, t)
            row["gust"] = _metrics(row["gust_y"], t)
            vv, vp = noise_variances(full)
            row["sd_phi"] = {src: float(np.sqrt(intensity(a) * vv + intensity(b) * vp))
                             for src, (a, b) in noise.items()}
        compare[(law, tau, hz)] = row
        disk[(law, tau, hz)] = disk_two_ways(model, law, 1.0, tau, hz, builder=builder)
    return compare, disk


def _indi_numbers(model, build, scale, taus):
    t = np.linspace(0.0, T_END, 5001)
    wf = 2 * np.pi * FILTER_HZ
    out = {"gain_boundary": _bisect(lambda x: indi.stable(build(model, "indi", x, 0.016)), 1.0, 3.0),
           "sup_sync": {hz: float(np.max(np.abs(indi.response(indi.delay_channel(model, "indi", 1.0, hz),
                                                               OMEGA_DELAY)))) for hz in (None, FILTER_HZ)},
           "long_delay_unstable": sum(not indi.stable(build(model, "indi", 1.0, tau, hz))
                                      for tau in LONG_DELAYS for hz in (None, FILTER_HZ)),
           "desync_pade": _bisect(lambda x: indi.stable(build(model, "indi", 1.0, x, FILTER_HZ, sync=False)),
                                  0.0, 0.05),
           "desync_exact": indi.delay_margin(indi.delay_channel(model, "indi", 1.0, FILTER_HZ, sync=False),
                                             OMEGA_DELAY),
           "desync_analytic": np.pi / (2 * wf), "outer_at_wf": _outer_size(model, wf),
           "zero_delay_mp": scale * _metrics(_phi_impulse(build(model, "indi", 1.0), t), t)[0],
           "delay_mp": {tau: scale * _metrics(_phi_impulse(build(model, "indi", 1.0, tau, None), t), t)[0]
                        for tau in taus}}
    return out


def indi_study(model=None, gains=GAINS, taus=REGION_TAUS, conditions=CONDITIONS, boundary_taus=DELAYS_S, noise=None,
               builder=None):
    """Every quantity the (gain, delay) and INDI section reports; ``builder`` replaces
    models.flight.indi.closed_loop in the closed loops (tests), ``noise`` the accelerometer work's figures
    ({source: (sd vdot, sd pdot)})."""
    model = model or lat.lateral()
    build = builder or indi.closed_loop
    noise = noise or noise_figures()
    t = np.linspace(0.0, T_END, 5001)
    scale = np.radians(MP_FLIGHT_DEG) / _metrics(_phi_impulse(build(model, "nominal"), t), t)[0]
    q = tuple(intensity(x) for x in noise[PRIMARY])
    region = _region(model, build, gains, taus, scale, q)

    tau_max, sup_gain = {}, {}
    for filtered in (False, True):
        chans = [indi.delay_channel(model, "fafb", float(g), FILTER_HZ if filtered else None) for g in gains]
        tau_max[filtered] = np.array([indi.delay_margin(ch, OMEGA_DELAY) for ch in chans])
        sup_gain[filtered] = np.array([np.max(np.abs(indi.response(ch, OMEGA_DELAY))) for ch in chans])
    boundary = {tau: {"pade": fafb_study.largest_stable_gain(model, tau, FILTER_HZ),
                      "exact": gain_boundary_exact(model, tau, FILTER_HZ)} for tau in boundary_taus}
    compare, disk = _compare(model, build, conditions, scale, noise, builder)

    routes = {"command_is_fafb": _rel(build(model, "indi", 1.0, u0="command"), fafb.closed_loop(model, "fafb")),
              "inversion": _rel(build(model, "indi", 1.0), indi.inversion(model))}
    for hz in (None, FILTER_HZ):
        routes[f"fafb_delayed{'_filtered' if hz else ''}"] = _rel(
            build(model, "fafb", 0.8, 0.016, hz), fafb.closed_loop_delayed(model, 0.8, 0.016, filter_hz=hz))
    limit = {g: _rel(build(model, "fafb", g), indi.inversion(model)) for g in (100.0, 200.0, 400.0)}

    nfull = build(model, "fafb", 1.0, 0.016, FILTER_HZ, full=True)
    h2 = noise_variances(nfull)
    sim, exact, se = noise_simulation(nfull, q)
    noise_check = {"loop": ("fafb", 0.016, FILTER_HZ), "h2": q[0] * h2[0] + q[1] * h2[1],
                   "quad": noise_quadrature(nfull, q), "sim": sim, "sim_exact": exact, "se": se}
    return IndiStudy(model, fafb.loop_gain(model), noise, scale, np.radians(MP_FLIGHT_DEG), np.asarray(gains),
                     tuple(taus), region, tau_max, sup_gain, boundary, compare, routes, limit,
                     _indi_numbers(model, build, scale, boundary_taus), noise_check, disk)


def _outer_size(model, w, c_r=1.0, g=1.0):
    """|(c_r K_y + g K_i M A)(j w I - A)^-1 B| at w: the attitude law's and the plant's own terms,
    which the inner-loop formulas (s + w_f e^(-s tau) = 0 for INDI unsynchronised, 1 + gamma k e^(-s tau)
    for FAFB) leave out; c_r = 1, g = 1 is INDI's law, c_r = 1 + gamma k, g = gamma FAFB's."""
    ky = np.array([0.0, roll.K3 * roll.K2, roll.K3 * roll.K1])
    km = fafb.gain(model) @ lat.M @ model.A
    x = np.linalg.solve(1j * w * np.eye(3) - model.A, model.B[:, 0])
    return float(abs((c_r * ky + g * km[0]) @ x))


def _pure_delay_disk(st):
    """FAFB with a pure delay: at high frequency S_u = 1/(1 + gamma k H), and where H = -1 that gives
    alpha = 2 (1 - gamma k)/(1 + gamma k). Over the grid points where that is what limits alpha (below
    0.8 of the no-delay value) and gamma k <= 0.85 (nearer 1 the peak is narrower than the grid), the
    largest |alpha/formula - 1| in units of its tolerance (beta/(1 - gamma k))^2, beta the outer terms'
    size at w = pi/tau: they stand about 90 deg from the inner loop's at the crossing, so they enter
    to second order. Returns (that worst ratio, the number of points)."""
    a = st.region[False]["alpha"]
    gk = st.gains * st.k
    formula = 2 * (1 - gk) / (1 + gk)
    worst, n = 0.0, 0
    for i, tau in enumerate(st.taus):
        if tau <= 0:
            continue
        for j, g in enumerate(st.gains):
            if not (formula[j] < 0.8 * a[0, j] and gk[j] <= 0.85) or not np.isfinite(a[i, j]):
                continue
            beta = _outer_size(st.model, np.pi / tau, 1 + gk[j], g)
            worst = max(worst, abs(a[i, j] / formula[j] - 1) / (beta / (1 - gk[j])) ** 2)
            n += 1
    return worst, n


def reductions(st, law, tau, hz):
    """Per cent reductions of ``law`` at (tau, filter) against the nominal loop: {'impulse': {Mp, e2},
    'gust': {Mp, e2}}, NaN when the loop is unstable (the definitions of analysis/flight/fafb.py)."""
    row, nom = st.compare[(law, tau, hz)], st.compare[("nominal", 0.0, None)]
    out = {}
    for name in ("impulse", "gust"):
        if not row["stable"]:
            out[name] = {"Mp": np.nan, "e2": np.nan}
            continue
        out[name] = percent_reduction(nom[name], row[name])
    return out


def _ms(tau):
    return f"{1000 * tau:.0f}ms"


def _cond(tau, hz):
    return _ms(tau) + (f"_{hz:.0f}Hz" if hz else "")


def indi_checks(st):
    stage = "flight: INDI and the FAFB region"
    ref = "(4.40), (4.41), ch. 4.2.2.2"
    r = st.routes
    out = [bound_check("flight.indi.fafb_is_indi_on_the_command", "(4.40)", r["command_is_fafb"], SAME, "relative",
                       stage=stage,
                       note="INDI u = u_0 + K_i (M B u_r - M xdot) with u_0 := u_r (the command, not the actuator's "
                            "output), built by models/flight/indi.py, against FAFB from models/flight/fafb.py's "
                            "algebraic solution: the same closed loop, every channel over 0.01-1000 rad/s"),
           bound_check("flight.indi.inversion", "(4.40), (4.41)", r["inversion"], SAME, "relative", stage=stage,
                       note="INDI with the modelled u_0 and no delay, closed by python-control's feedback, against "
                            "the written solution u = u_r - K_i M (A x + G d)/k - d_i (an exact inversion)")]
    for key, tag in (("fafb_delayed", "16ms"), ("fafb_delayed_filtered", "16ms_50Hz")):
        out.append(bound_check(f"flight.indi.fafb_route_{tag}", ref, r[key], SAME, "relative", stage=stage,
                               note="FAFB, gamma = 0.8, 16 ms Pade delay" + (" and the 50 Hz pole" if "filt" in key
                                                                              else "") +
                                    ": this module's builder (delay cut, closed by feedback) against "
                                    "models/flight/fafb.py's closed_loop_delayed"))
    g = sorted(st.limit)
    ratio = st.limit[g[-2]] / st.limit[g[-1]]
    out.append(absolute_check("flight.indi.high_gain_limit", "(4.40)", ratio, g[-1] / g[-2], 0.01 * g[-1] / g[-2],
                              "ratio", stage=stage,
                              note=f"FAFB's distance from the inversion at gamma = {g[-2]:g} over that at {g[-1]:g}: "
                                   "(1 + gamma k) u = (1 + gamma k) u_r - gamma K_i M (...) tends to INDI as 1/gamma, "
                                   "so doubling gamma halves it; 1 % for the next order (a/gamma, a of order 1)"))
    out.append(absolute_check("flight.indi.impulse_cancelled", "(4.40)", st.indi["zero_delay_mp"] / st.mp_nominal,
                              0.0, SAME, "of nominal", stage=stage,
                              note="roll peak after the actuator impulse, INDI without delay over nominal: u + d_i "
                                   "does not contain d_i, so nothing reaches the roll"))
    for tau in st.indi["delay_mp"]:
        expected = st.model.params["L_R"] * st.scale * tau
        out.append(relative_check(f"flight.indi.delay_leaves_{_ms(tau)}", "ch. 4.2.2.2",
                                  st.indi["delay_mp"][tau], expected, _delay_mp_tol(st.model, tau), "rad", stage=stage,
                                  note=f"INDI's roll peak after the impulse with {1000 * tau:.0f} ms (synchronised): "
                                       "the cancellation arrives one delay late, so the roll takes L_R tau per unit "
                                       "impulse; tolerance |L_p - L_R K3 K2| tau, the rate's own decay within the "
                                       "delay"))
    out.append(absolute_check("flight.indi.gain_boundary_16ms", ref, st.indi["gain_boundary"], 2.0 / st.k, 1e-3,
                              "lambda", stage=stage,
                              note="largest stable INDI gain lambda with 16 ms (Pade, synchronised, bisection): "
                                   "the inner loop left is 1 - (1 - lambda k) e^(-s tau), stable for |1 - lambda k| "
                                   "< 1, so lambda < 2/k"))
    for hz, sup in st.indi["sup_sync"].items():
        out.append(bound_check(f"flight.indi.sync_small_gain{'_50Hz' if hz else ''}", ref, sup, 1.0, "|G|",
                               strict=True, stage=stage,
                               note="sup over w of the delay channel's |G(jw)|, INDI synchronised, lambda = 1"
                                    + (", 50 Hz pole" if hz else "") + ": below 1, so by the small-gain theorem no "
                                    "delay destabilises it"))
    out.append(absolute_check("flight.indi.sync_long_delay", ref, st.indi["long_delay_unstable"], 0, 0,
                              "unstable loops", stage=stage,
                              note=f"INDI synchronised with {', '.join(f'{1000 * x:.0f}' for x in LONG_DELAYS)} ms, "
                                   "with and without the pole: Pade eigenvalues, expected stable (small gain above)"))
    out.append(relative_check("flight.indi.desync_boundary", ref, st.indi["desync_pade"], st.indi["desync_exact"],
                              BOUNDARY_REL, "s", stage=stage,
                              note="largest stable delay of INDI with u_0 filtered but not delayed: bisection on the "
                                   "Pade loop's eigenvalues against the exact delay's first crossing of the axis"))
    out.append(relative_check("flight.indi.desync_quarter_period", ref, st.indi["desync_exact"],
                              st.indi["desync_analytic"], st.indi["outer_at_wf"], "s", stage=stage,
                              note="the same against s + w_f e^(-s tau) = 0: tau = pi/(2 w_f) = 5 ms; tolerance the "
                                   "outer terms' size at w_f, |(K_y + K_i M A)(j w_f - A)^-1 B|, which that formula "
                                   "leaves out"))

    # the region
    taus = np.asarray(st.taus)
    for filtered in (False, True):
        code = st.region[filtered]["code"]
        predicted = (taus[:, None] < st.tau_max[filtered][None, :]) | (taus[:, None] == 0)
        wrong = int(np.sum((code > 0) != predicted))
        tag = "50Hz" if filtered else "pure"
        out.append(absolute_check(f"flight.fafb.region.stability_{tag}", ref, wrong, 0, 0, "grid points", stage=stage,
                                  note="grid points whose stability (Pade eigenvalues) differs from the exact delay's "
                                       "prediction, stable while tau < the first crossing of 1 - e^(-s tau) G(s) = 0 "
                                       f"({len(st.gains)} gains x {len(taus)} delays" +
                                       (", 50 Hz pole)" if filtered else ", pure delay)")))
    below = st.gains * st.k < 1
    out.append(bound_check("flight.fafb.region.small_gain", ref, float(np.max(st.sup_gain[False][below])), 1.0, "|G|",
                           strict=True, stage=stage,
                           note="largest sup |G(jw)| of FAFB's delay channel over the gains below 1/k: below 1, so "
                                "every delay is stable for gamma k < 1 (small gain)"))
    out.append(bound_check("flight.fafb.region.neutral_above", ref,
                           float(np.max(st.tau_max[False][~below])) if np.any(~below) else 0.0, 0.0, "s", stage=stage,
                           note="largest exact-delay margin over the gains above 1/k with a pure delay: 0, |G| tends "
                                "to gamma k > 1 at high frequency, a neutral loop that any delay destabilises"))
    worst, n = _pure_delay_disk(st)
    if n:
        out.append(bound_check("flight.fafb.region.disk_pure_delay", ref, worst, 1.0, "of tolerance", stage=stage,
                               note=f"disk margin at the actuator input of FAFB with a pure delay ({n} grid points, "
                                    "return-difference route) against 2 (1 - gamma k)/(1 + gamma k), from "
                                    "S_u = 1/(1 + gamma k H) where H = -1; worst deviation in units of its "
                                    "tolerance (beta/(1 - gamma k))^2, beta the outer terms at pi/tau"))
    for tau, b in st.boundary.items():
        out.append(relative_check(f"flight.fafb.region.boundary_{_ms(tau)}_50Hz", ref, b["pade"], b["exact"],
                                  BOUNDARY_REL, "gamma", stage=stage,
                                  note=f"largest stable FAFB gain with {1000 * tau:.0f} ms and the 50 Hz pole: "
                                       "analysis/flight/fafb.py's bisection on the Pade loop's eigenvalues against "
                                       "the exact delay (bisection on the first crossing)"))

    nc = st.noise_check
    label = _cond(*nc["loop"][1:])
    out.append(relative_check(f"flight.indi.noise.quadrature_{label}", ref, nc["quad"], nc["h2"], QUAD_REL,
                              "rad^2", stage=stage,
                              note="roll-angle variance from the pdot and vdot estimate noise (dissertation array), "
                                   "FAFB gamma = 1: Lyapunov (H2) against the quadrature of |G(jw)|^2 q"))
    out.append(absolute_check(f"flight.indi.noise.simulation_{label}", ref, nc["sim"], nc["h2"], SIM_SE * nc["se"],
                              "rad^2", stage=stage,
                              note=f"the same against a seeded simulation ({SIM_STEPS} steps of {1000 * SIM_DT:g} ms, "
                                   f"exact discretisation); tolerance {SIM_SE:g} standard errors of a sample variance, "
                                   "from the process's own autocovariance"))

    for (law, tau, hz), d in st.disk.items():
        name = f"flight.indi.disk.{law}.{_cond(tau, hz)}"
        if d["cut"] is None:
            out.append(absolute_check(name + ".inversion", ref, d["rd"], 2.0, 1e-6, "alpha", stage=stage,
                                      note="INDI without delay: S_u = 0 (u + d_i does not contain d_i), so the "
                                           "balanced disk margin 1/max|S_u - 1/2| is 2; the cut loop does not exist "
                                           "(its modelled u_0 = u is an integrator of infinite gain)"))
            continue
        how = ("ct.disk_margins of its state space" if d["how"] == "state space" else
               "from the cut blocks' frequency responses: the Pade's unit feedthrough makes its state space singular")
        out.append(relative_check(name + ".two_ways", ref, d["cut"], d["rd"], 1e-6, "alpha", stage=stage,
                                  note=f"balanced disk margin at the actuator input: L with the loop cut there ({how}) "
                                       "against 1/max|S_u - 1/2| from the closed loop's response to d_i, the same "
                                       "frequency grid"))
        if law != "nominal" and tau > 0 and d["w"] * tau <= PADE_WT:
            out.append(relative_check(name + ".exact_delay", ref, d["rd"], d["exact"], 1e-3, "alpha", stage=stage,
                                      note=f"the same with the exact delay e^(-j w tau) in the cut: worst at w tau = "
                                           f"{d['w'] * tau:.2f} <= {PADE_WT:g}, where the Pade(6)'s phase error is "
                                           "below 1e-5 rad"))
    for tau in [x for _, x, hz in st.disk if _ == "indi" and x > 0 and hz is None]:
        d = st.disk[("indi", tau, None)]
        out.append(relative_check(f"flight.indi.disk.indi.{_ms(tau)}.two_thirds", ref, d["rd"], 2.0 / 3.0,
                                  _outer_size(st.model, np.pi / tau), "alpha", stage=stage,
                                  note="INDI with a pure delay: S_u = (1 - H)/(1 + outer terms), so without them "
                                       "max|S_u - 1/2| = |1/2 - e^(-j pi)| = 3/2 and alpha = 2/3; tolerance the "
                                       "outer terms' size at w = pi/tau"))
    for (law, tau, hz), row in st.compare.items():
        if law == "indi" and row["stable"]:
            out.append(absolute_check(f"flight.indi.gust_drift.{_cond(tau, hz)}", "(4.62)", float(row["gust_y"][-1]),
                                      GUST_S, 0.01 * GUST_S, "m", stage=stage,
                                      note=f"lateral position {T_END:g} s after the {GUST_S:g} s, 1 m/s gust under "
                                           "INDI: with no position loop it too moves with the air by the gust's "
                                           "integral"))
    return out


def _delay_mp_tol(model, tau):
    """Within the delay nothing cancels the roll rate's own dynamics and the attitude law's rate term:
    pdot = (L_p - L_R K3 K2) p, so the rate left by the impulse changes by that rate times tau; the
    peak is allowed that first-order term (relative)."""
    p = model.params
    return float(abs(p["L_p"] - p["L_R"] * roll.K3 * roll.K2) * tau)
