"""The loops specialized for 4 states whose first two are the measured positions.

Both rotary labs have this shape.  The filters, the zeroing and the gain are folded
into one recursion for the demand ``u``, so a sample costs one multiply-add chain; the
batch kernel keeps every per-run value of a block in one flat array so that LLVM
vectorizes the loop over the gains.  :func:`finish_metrics` reduces the accumulated sums
to the step metrics.  The arguments are the named tuples of :mod:`flexlab.sim.kernels`;
every function is compiled where it is defined.  They contract multiplies and adds into
FMAs (``fastmath={"contract"}``); the trajectories stay within ~1e-14 of the reference
loop's.
"""

from __future__ import annotations

import numpy as np

from flexlab.sim.jit import jit, prange
from flexlab.sim.kernel_windows import fresh_metrics, next_window, store_window, window_sample


@jit(inline=True)
def _coeffs42(A, Bv, C, k0, k1, k2, k3, kig, fa0, fa1, fb0, fb1, dt):  # pragma: no cover
    # the loop folded into one linear update (n = 4 states, p = 2 positions).  With
    # r = C x the raw readings, rp the previous ones and v the previous velocities,
    # v' = fa v + fb (r - rp) and u = k0 (ref - r0 + z0) - k1 (r1 - z1) - k2 v0' - k3 v1'
    # + ki z, so u = Lx . x + Lp . rp + Lv . v + k0 ref + ki z + cz.  Stepping it once,
    # u[k+1] = al . x[k] + be . rp[k] + ga . v[k] + k0 ref[k+1] + ki (z[k] + T ref[k])
    # + c + lb sat(u[k]): the saturated demand enters by one multiply-add.
    h0 = k0 + k2 * fb0
    h1 = k1 + k3 * fb1
    lx0 = -(h0 * C[0, 0] + h1 * C[1, 0])
    lx1 = -(h0 * C[0, 1] + h1 * C[1, 1])
    lx2 = -(h0 * C[0, 2] + h1 * C[1, 2])
    lx3 = -(h0 * C[0, 3] + h1 * C[1, 3])
    lp0, lp1 = k2 * fb0, k3 * fb1
    lv0, lv1 = -k2 * fa0, -k3 * fa1
    q0 = lp0 + lv0 * fb0 - kig * dt
    q1 = lp1 + lv1 * fb1
    al0 = (lx0 * A[0, 0] + lx1 * A[1, 0]) + (lx2 * A[2, 0] + lx3 * A[3, 0]) \
        + (q0 * C[0, 0] + q1 * C[1, 0])
    al1 = (lx0 * A[0, 1] + lx1 * A[1, 1]) + (lx2 * A[2, 1] + lx3 * A[3, 1]) \
        + (q0 * C[0, 1] + q1 * C[1, 1])
    al2 = (lx0 * A[0, 2] + lx1 * A[1, 2]) + (lx2 * A[2, 2] + lx3 * A[3, 2]) \
        + (q0 * C[0, 2] + q1 * C[1, 2])
    al3 = (lx0 * A[0, 3] + lx1 * A[1, 3]) + (lx2 * A[2, 3] + lx3 * A[3, 3]) \
        + (q0 * C[0, 3] + q1 * C[1, 3])
    lb = (lx0 * Bv[0] + lx1 * Bv[1]) + (lx2 * Bv[2] + lx3 * Bv[3])
    return (lx0, lx1, lx2, lx3, lp0, lp1, al0, al1, al2, al3, -lv0 * fb0, -lv1 * fb1,
            lv0 * fa0, lv1 * fa1, lb)


@jit(inline=True)
def _sizes42(Pl, Ct):  # pragma: no cover - compiled by numba
    # plants, gains, samples; the filter coefficients and the limits of both positions
    return (Pl.Ad.shape[0], Ct.gain.shape[1], Ct.setpoint.shape[0], Ct.fa[0], Ct.fa[1],
            Ct.fb[0], Ct.fb[1], Ct.limit[0], Ct.limit[1])


@jit(inline=True)
def _plant42(A, Bv):  # pragma: no cover - compiled by numba
    # the entries of Ad and Bd of one plant, row by row
    return (A[0, 0], A[0, 1], A[0, 2], A[0, 3], A[1, 0], A[1, 1], A[1, 2], A[1, 3],
            A[2, 0], A[2, 1], A[2, 2], A[2, 3], A[3, 0], A[3, 1], A[3, 2], A[3, 3],
            Bv[0], Bv[1], Bv[2], Bv[3])


@jit(inline=True)
def _start42(A, Bv, C, Ct, x0, pl, j):  # pragma: no cover - compiled by numba
    # run (pl, j) before its first sample: its state, the zeros of its positions, its
    # first demand and the coefficients of its folded update (see _coeffs42)
    k0, kig, dt = Ct.gain[0, j], Ct.ki[j], Ct.dt
    (lx0, lx1, lx2, lx3, lp0, lp1, al0, al1, al2, al3, be0, be1, ga0, ga1,
     lb) = _coeffs42(A, Bv, C, k0, Ct.gain[1, j], Ct.gain[2, j], Ct.gain[3, j], kig,
                     Ct.fa[0], Ct.fa[1], Ct.fb[0], Ct.fb[1], dt)
    x0_, x1_, x2_, x3_ = x0[pl, 0, j], x0[pl, 1, j], x0[pl, 2, j], x0[pl, 3, j]
    z0 = x0_ if Ct.zero_mask[0] else 0.0
    z1 = x1_ if Ct.zero_mask[1] else 0.0
    cz = k0 * z0 + Ct.gain[1, j] * z1
    u = ((lx0 * x0_ + lx1 * x1_) + (lx2 * x2_ + lx3 * x3_)) \
        + (lp0 * x0_ + lp1 * x1_) + (k0 * Ct.setpoint[0] + cz)
    return (x0_, x1_, x2_, x3_, u, al0, al1, al2, al3, be0, be1, ga0, ga1, lb, k0, kig,
            cz + kig * dt * z0, z0)


@jit(fastmath={"contract"})
def kernel42_scalar(Pl, Ct, Wn, Out, Rec):  # pragma: no cover - compiled by numba
    """Run-major, ``n = 4`` and ``p = 2`` unrolled, the folded update of ``_coeffs42``."""
    setpoint, vmax, dt = Ct.setpoint, Ct.vmax, Ct.dt
    win, defl = Wn.win, Wn.defl
    record, rec_pos, rec_vel, rec_u, rec_x = Rec
    # run-major, n = 4 and p = 2 unrolled into locals, the folded update (see _coeffs42);
    # the positions are the first two states (C = [I 0], checked by the engine)
    n_plants, ng, nk, fa0, fa1, fb0, fb1, lim0, lim1 = _sizes42(Pl, Ct)
    inf = np.inf
    for pl in range(n_plants):
        A, Bv, C = Pl.Ad[pl], Pl.Bd[pl], Pl.Cp[pl]
        (a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32, a33,
         b0, b1, b2, b3) = _plant42(A, Bv)
        for g in range(ng):
            # the start of _start42 written out: moved there, this loop's compiled code
            # rounds differently (by an ulp) from the reference it is tested against
            gain, ki, zero_mask, x0 = Ct.gain, Ct.ki, Ct.zero_mask, Pl.x0
            k0 = gain[0, g]
            kig = ki[g]
            (lx0, lx1, lx2, lx3, lp0, lp1, al0, al1, al2, al3, be0, be1, ga0, ga1,
             lb) = _coeffs42(A, Bv, C, k0, gain[1, g], gain[2, g], gain[3, g], kig,
                             fa0, fa1, fb0, fb1, dt)
            x0_, x1_, x2_, x3_ = x0[pl, 0, g], x0[pl, 1, g], x0[pl, 2, g], x0[pl, 3, g]
            rp0 = x0_
            rp1 = x1_
            z0 = rp0 if zero_mask[0] else 0.0
            z1 = rp1 if zero_mask[1] else 0.0
            cz = k0 * z0 + gain[1, g] * z1
            c1 = cz + kig * dt * z0
            u = ((lx0 * x0_ + lx1 * x1_) + (lx2 * x2_ + lx3 * x3_)) \
                + (lp0 * rp0 + lp1 * rp1) + (k0 * setpoint[0] + cz)
            v0, v1, zint = 0.0, 0.0, 0.0
            st = -1
            cw = -1
            m = fresh_metrics()
            tg = (0.0, inf, 1.0, nk)
            for k in range(nk):
                ref = setpoint[k]
                refn = setpoint[k + 1] if k + 1 < nk else ref
                r0 = x0_
                r1 = x1_
                vn0 = fa0 * v0 + fb0 * (r0 - rp0)
                vn1 = fa1 * v1 + fb1 * (r1 - rp1)
                zn = zint + dt * (ref - (r0 - z0))
                ap = min(max(u, -vmax), vmax)
                if (st >= 0) | ~((abs(r0) <= lim0) & (abs(r1) <= lim1) & (abs(u) < inf)):
                    if st < 0:  # a branch (the store keeps it one): off the critical path
                        st = k
                        Out.stop[pl, g] = k
                    ap = 0.0
                if record:
                    rec_u[k, pl, g] = u
                    rec_pos[k, pl, 0, g] = r0
                    rec_pos[k, pl, 1, g] = r1
                    rec_vel[k, pl, 0, g] = vn0
                    rec_vel[k, pl, 1, g] = vn1
                    rec_x[k, pl, 0, g] = x0_
                    rec_x[k, pl, 1, g] = x1_
                    rec_x[k, pl, 2, g] = x2_
                    rec_x[k, pl, 3, g] = x3_
                w = win[k]
                if w != cw:  # a new window: store the finished one, start the next
                    m, tg = next_window(Out, Wn, cw, w, pl, g, m, tg)
                    cw = w
                # outside a window the sums run too; they are reset before the next one
                m = window_sample(m, tg, k, r0, abs(r0 if defl == 0 else r1) if defl >= 0
                                  else 0.0, u)
                # the terms known before this sample first: x and sat(u) last
                u = (((be0 * rp0 + be1 * rp1) + (ga0 * v0 + ga1 * v1))
                     + ((k0 * refn + kig * (zint + dt * ref)) + c1)) \
                    + ((al0 * x0_ + al1 * x1_) + (al2 * x2_ + al3 * x3_)) + lb * ap
                n0 = (a00 * x0_ + a01 * x1_) + (a02 * x2_ + a03 * x3_) + b0 * ap
                n1 = (a10 * x0_ + a11 * x1_) + (a12 * x2_ + a13 * x3_) + b1 * ap
                n2 = (a20 * x0_ + a21 * x1_) + (a22 * x2_ + a23 * x3_) + b2 * ap
                n3 = (a30 * x0_ + a31 * x1_) + (a32 * x2_ + a33 * x3_) + b3 * ap
                x0_, x1_, x2_, x3_ = n0, n1, n2, n3
                rp0, rp1, v0, v1, zint = r0, r1, vn0, vn1, zn
            if cw >= 0:
                store_window(Out, cw, pl, g, m)
            Out.stop[pl, g] = st


#: Gains per block of the n = 4, p = 2 batch kernel (its per-run state, ~30 doubles a
#: gain, stays in the L1 cache).
BLOCK42 = 128


@jit(parallel=True, fastmath={"contract"})
def kernel42_batch(Pl, Ct, Wn, Out, Rec):  # pragma: no cover - compiled by numba
    """Time-major over blocks of gains on the cores, the folded update of ``_coeffs42``."""
    setpoint, vmax, dt = Ct.setpoint, Ct.vmax, Ct.dt
    record, rec_pos, rec_vel, rec_u, rec_x = Rec
    # time-major over blocks of gains, n = 4 and p = 2, the folded update of _coeffs42:
    # one branch-free loop body per sample over the block.  Every per-run quantity lives
    # in one flat array F at offsets that are multiples of the (constant) block size, so
    # the compiler sees that the rows do not overlap and vectorizes the loop over gains.
    # The positions are the first two states (C = [I 0], checked by the engine).
    n_plants, ng, nk, fa0, fa1, fb0, fb1, lim0, lim1 = _sizes42(Pl, Ct)
    inf = np.inf
    bs = BLOCK42
    d1 = Wn.defl == 1
    dlim = inf if Wn.defl >= 0 else 0.0  # with no deflection signal: 0 (never the maximum)
    n_blocks = (ng + bs - 1) // bs
    out_last, out_e0, out_e1, out_over, out_defl, out_volt, out_tail, stop = Out
    for task in prange(n_plants * n_blocks):  # blocks are independent: one per thread
        # the outputs as a tuple of the arrays themselves (a tuple argument's arrays are
        # copied into the threads: written there, they are lost)
        outs = (out_last, out_e0, out_e1, out_over, out_defl, out_volt, out_tail)
        pl = task // n_blocks
        b0_ = (task % n_blocks) * bs
        m = min(bs, ng - b0_)
        F = np.zeros(29 * BLOCK42)
        # rows: 0-3 x, 4-5 previous readings, 6-7 velocities, 8 integral, 9 demand,
        # 10-13 al, 14-15 be, 16-17 ga, 18 lb, 19 k0, 20 ki, 21 c1, 22 z0,
        # 23-28 metrics e0, e1, over, defl, volt, tail
        Iv = np.zeros(2 * BLOCK42, dtype=np.int64)  # stop sample, last sample outside band
        A, Bv, C = Pl.Ad[pl], Pl.Bd[pl], Pl.Cp[pl]
        (a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32, a33,
         b0, b1, b2, b3) = _plant42(A, Bv)
        for g in range(m):
            (F[g], F[bs + g], F[2 * bs + g], F[3 * bs + g], F[9 * bs + g], F[10 * bs + g],
             F[11 * bs + g], F[12 * bs + g], F[13 * bs + g], F[14 * bs + g], F[15 * bs + g],
             F[16 * bs + g], F[17 * bs + g], F[18 * bs + g], F[19 * bs + g], F[20 * bs + g],
             F[21 * bs + g], F[22 * bs + g]) = _start42(A, Bv, C, Ct, Pl.x0, pl, b0_ + g)
            F[4 * bs + g], F[5 * bs + g] = F[g], F[bs + g]
            F[6 * bs + g], F[7 * bs + g], F[8 * bs + g] = 0.0, 0.0, 0.0
            Iv[g] = -1
        cw = -1
        tg = (0.0, inf, 1.0, nk)
        for k in range(nk + 1):
            w = Wn.win[k] if k < nk else -2
            if w != cw:  # a new window: store the finished one, start the next
                for g in range(m):
                    fresh, tg = next_window(outs, Wn, cw, w, pl, b0_ + g, (
                        Iv[bs + g], F[23 * bs + g], F[24 * bs + g], F[25 * bs + g],
                        F[26 * bs + g], F[27 * bs + g], F[28 * bs + g]), tg)
                    (Iv[bs + g], F[23 * bs + g], F[24 * bs + g], F[25 * bs + g],
                     F[26 * bs + g], F[27 * bs + g], F[28 * bs + g]) = fresh
                cw = w
            if k == nk:
                break
            fin, lim, sgn, t0w = tg
            ref = setpoint[k]
            refn = setpoint[k + 1] if k + 1 < nk else ref
            tf = k >= t0w
            km1 = k - 1
            if record:  # the state and the demand before the step
                for g in range(m):
                    rec_u[k, pl, b0_ + g] = F[9 * bs + g]
                    rec_x[k, pl, 0, b0_ + g] = F[g]
                    rec_x[k, pl, 1, b0_ + g] = F[bs + g]
                    rec_x[k, pl, 2, b0_ + g] = F[2 * bs + g]
                    rec_x[k, pl, 3, b0_ + g] = F[3 * bs + g]
            for g in range(m):
                x0_, x1_, x2_, x3_ = F[g], F[bs + g], F[2 * bs + g], F[3 * bs + g]
                rp0, rp1 = F[4 * bs + g], F[5 * bs + g]
                v0, v1, zint, u = F[6 * bs + g], F[7 * bs + g], F[8 * bs + g], F[9 * bs + g]
                r0 = x0_
                r1 = x1_
                vn0 = fa0 * v0 + fb0 * (r0 - rp0)
                vn1 = fa1 * v1 + fb1 * (r1 - rp1)
                ok = (abs(r0) <= lim0) & (abs(r1) <= lim1) & (abs(u) < inf)
                s_ = Iv[g]
                s_ = k if (s_ < 0) & (~ok) else s_
                Iv[g] = s_
                ap = min(max(u, -vmax), vmax) if s_ < 0 else 0.0
                err = r0 - fin
                aerr = abs(err)
                out = aerr > lim
                mlg = Iv[bs + g]
                F[24 * bs + g] = aerr if (~out) & (mlg == km1) else F[24 * bs + g]
                Iv[bs + g] = k if out else mlg
                F[23 * bs + g] = aerr if out else F[23 * bs + g]
                F[25 * bs + g] = max(F[25 * bs + g], sgn * err)
                rd = r1 if d1 else r0
                F[26 * bs + g] = max(F[26 * bs + g], min(abs(rd), dlim))
                F[27 * bs + g] = max(F[27 * bs + g], abs(u))
                F[28 * bs + g] += r0 if tf else 0.0
                F[9 * bs + g] = (((F[14 * bs + g] * rp0 + F[15 * bs + g] * rp1)
                                  + (F[16 * bs + g] * v0 + F[17 * bs + g] * v1))
                                 + ((F[19 * bs + g] * refn + F[20 * bs + g] * (zint + dt * ref))
                                    + F[21 * bs + g])) \
                    + ((F[10 * bs + g] * x0_ + F[11 * bs + g] * x1_)
                       + (F[12 * bs + g] * x2_ + F[13 * bs + g] * x3_)) + F[18 * bs + g] * ap
                F[g] = (a00 * x0_ + a01 * x1_) + (a02 * x2_ + a03 * x3_) + b0 * ap
                F[bs + g] = (a10 * x0_ + a11 * x1_) + (a12 * x2_ + a13 * x3_) + b1 * ap
                F[2 * bs + g] = (a20 * x0_ + a21 * x1_) + (a22 * x2_ + a23 * x3_) + b2 * ap
                F[3 * bs + g] = (a30 * x0_ + a31 * x1_) + (a32 * x2_ + a33 * x3_) + b3 * ap
                F[4 * bs + g], F[5 * bs + g] = r0, r1
                F[6 * bs + g], F[7 * bs + g] = vn0, vn1
                F[8 * bs + g] = zint + dt * (ref - (r0 - F[22 * bs + g]))
            if record:  # the readings and the velocities of the step
                for g in range(m):
                    rec_pos[k, pl, 0, b0_ + g] = F[4 * bs + g]
                    rec_pos[k, pl, 1, b0_ + g] = F[5 * bs + g]
                    rec_vel[k, pl, 0, b0_ + g] = F[6 * bs + g]
                    rec_vel[k, pl, 1, b0_ + g] = F[7 * bs + g]
        for g in range(m):
            stop[pl, b0_ + g] = Iv[g]


@jit(inline=True)
def _max_nan(m, v):  # pragma: no cover - compiled by numba
    # the larger of m and v, NaN once either is (as the numpy metrics' np.max)
    if v > m or v != v:
        return v if m == m else m
    return m


@jit()
def finish_metrics(t, step_time, initial, final, wstop, tail, counted, band_abs, last, e0, e1,
                   over, defl, volt, tail_sum, stop, settle, po, sse, agg
                   ):  # pragma: no cover - compiled by numba
    # the metrics of engine._metrics from the accumulated sums, in one pass: per window
    # settle, po, sse (W, P, G) and over the counted windows agg (5, P, G) = settling
    # time, overshoot, worst steady-state error, deflection, voltage (inf/nan if stopped)
    nw, n_plants, ng = last.shape
    nt = t.shape[0]
    inf = np.inf
    for w in range(nw):
        sz = final[w] - initial[w]
        asz = abs(sz)
        lim = band_abs[w]
        end_last = wstop[w] - 1
        count = wstop[w] - tail[w]
        for pl in range(n_plants):
            for g in range(ng):
                lw = last[w, pl, g]
                if lw < 0:
                    st_ = 0.0
                elif lw == end_last:
                    st_ = inf
                else:
                    sf = min(max(lw, 0), nt - 2)
                    a, b = e0[w, pl, g], e1[w, pl, g]
                    frac = (a - lim) / (a - b) if a != b else 0.0
                    st_ = t[sf] + frac * (t[sf + 1] - t[sf]) - step_time[w]
                settle[w, pl, g] = st_
                po[w, pl, g] = max(0.0, over[w, pl, g]) / asz * 100.0
                sse[w, pl, g] = final[w] - tail_sum[w, pl, g] / count
    for pl in range(n_plants):
        for g in range(ng):
            if stop[pl, g] >= 0:
                agg[0, pl, g] = inf
                agg[1, pl, g] = inf
                agg[2, pl, g] = np.nan
                agg[3, pl, g] = inf
                agg[4, pl, g] = inf
                continue
            m0 = m1 = m3 = m4 = -inf
            bi = -1
            ba = 0.0
            for w in range(nw):
                if not counted[w]:
                    continue
                m0 = _max_nan(m0, settle[w, pl, g])
                m1 = _max_nan(m1, po[w, pl, g])
                m3 = _max_nan(m3, defl[w, pl, g])
                m4 = _max_nan(m4, volt[w, pl, g])
                a = abs(sse[w, pl, g])
                if bi < 0 or (ba == ba and (a != a or a > ba)):
                    bi, ba = w, a
            agg[0, pl, g] = m0
            agg[1, pl, g] = m1
            agg[2, pl, g] = sse[bi, pl, g] if bi >= 0 else np.nan
            agg[3, pl, g] = m3
            agg[4, pl, g] = m4
