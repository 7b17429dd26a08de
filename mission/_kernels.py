"""Compiled kernels of the path cost (numba): the same arithmetic as :meth:`mission.cost.PathCost.terms_numpy`.

Profiling showed the numpy cost at about 6 ms per population of 50 paths on paper-35 (the gathers of the
broad phase dominate), which would put the seed's budget of 55,000 evaluations at 6-7 s. :func:`path_costs`
takes each path in three passes: the positions of its samples (branch-free loops that vectorise) and its
dynamic excess at Gauss-Legendre nodes; the length; the clearance of every sample against the obstacles of
its broad-phase cell, last because it is the dearest. Nothing is allocated per path, and a path whose cost is
certainly above a given limit is given up between passes (an optimiser that only needs to know "better than
X or not" passes X). ``tests/mission/test_cost.py`` checks it against the numpy reference.

The obstacle-distance loop is written twice on purpose: in :func:`_obstacle_distance` (for the point queries
of the route search and :func:`margins`) and inlined in :func:`path_costs`, where a call per sample, even
inlined by numba, measured 2x slower for the whole kernel. A change to the distance maths goes into both;
the tests compare both with the numpy reference.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Reassociation and reciprocal division let LLVM vectorise the sample loops; no nnan/ninf: inf is a real value
# here (an unbounded limit, an empty margin).
FAST = {"nsz", "arcp", "contract", "reassoc"}

# Layout of the ``params`` vector of :func:`path_costs` (built once per cost by ``PathCost``).
(P_SPACING, P_MAX_PER_SEGMENT, P_CELL, P_NX, P_NY, P_SIZE_X, P_SIZE_Y, P_SIZE_Z, P_CLEARANCE, P_FLOOR,
 P_INFLUENCE, P_SAMPLE_MARGIN, P_V_MAX, P_TILT_MAX, P_GRAVITY, P_W_DYNAMIC, P_W_GEOMETRIC, P_MAX_LENGTH) = range(18)
N_PARAMS = 18
# Rows of the ``(7, P)`` result of :func:`path_costs`.
OUT_COST, OUT_LENGTH, OUT_VIOLATION, OUT_VIOLATED, OUT_DYNAMIC, OUT_MIN_MARGIN, OUT_COMPLETE = range(7)
# Table columns: the fields of ObstacleArrays in order (kind, cx, cy, cos_yaw, sin_yaw, hx, hy, base, top, reach).
T_KIND, T_CX, T_CY, T_COS, T_SIN, T_HX, T_HY, T_BASE, T_TOP = range(9)
# Three-point Gauss-Legendre nodes and weights on [0, 1], for the dynamic excess of each segment.
GL_U = np.array([0.5 - 0.5 * math.sqrt(0.6), 0.5, 0.5 + 0.5 * math.sqrt(0.6)])
GL_W = np.array([5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0])


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _obstacle_distance(px, py, pz, cell, cells, kind, cx, cy, cyaw, syaw, hx, hy, base, top, sentinel,
                       influence):
    best = influence
    for k in range(cells.shape[1]):
        j = cells[cell, k]
        if j == sentinel:
            break
        dx = px - cx[j]
        dy = py - cy[j]
        if kind[j] > 0.5:
            lx = cyaw[j] * dx + syaw[j] * dy
            ly = -syaw[j] * dx + cyaw[j] * dy
            qx = abs(lx) - hx[j]
            qy = abs(ly) - hy[j]
            ox = max(qx, 0.0)
            oy = max(qy, 0.0)
            dh = math.sqrt(ox * ox + oy * oy) + min(max(qx, qy), 0.0)
        else:
            dh = math.sqrt(dx * dx + dy * dy) - hx[j]
        dv = max(base[j] - pz, pz - top[j])
        oh = max(dh, 0.0)
        ov = max(dv, 0.0)
        d = math.sqrt(oh * oh + ov * ov) + min(max(dh, dv), 0.0)
        if d < best:
            best = d
    return best


@njit(cache=True, nogil=True, inline="always", error_model="numpy", fastmath=FAST)
def _control_polygon_length(y, m, slope, h, i):
    """Length of the Bezier control polygon of natural-spline segment ``i`` (an upper bound of its arc)."""
    third = h / 3.0
    e01 = 0.0
    e23 = 0.0
    e12 = 0.0
    for a in range(3):
        v0 = slope[i, a] - h * (2.0 * m[i, a] + m[i + 1, a]) / 6.0  # dp/ds at the segment's ends
        v1 = slope[i, a] + h * (m[i, a] + 2.0 * m[i + 1, a]) / 6.0
        p1 = y[i, a] + third * v0
        p2 = y[i + 1, a] - third * v1
        e01 += (third * v0) ** 2
        e23 += (third * v1) ** 2
        e12 += (p2 - p1) ** 2
    return math.sqrt(e01) + math.sqrt(e12) + math.sqrt(e23)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=FAST)
def path_costs(x, start, goal, limit, cells, table, params):
    """Cost and its terms for each row of ``x`` (P, 3K): the path through start, K waypoints and goal.

    Returns ``(7, P)``: cost, length, violation, violated (0/1), dynamic excess, minimum margin, complete (0/1).
    Each segment is sampled at ``ceil(L / spacing)`` equal parameter steps (at least 2, at most
    ``max_per_segment``), ``L`` the length of its Bezier control polygon, which is never shorter than the arc:
    a curved segment gets as many samples as its arc needs, not as its chord would suggest.

    ``limit`` (P,) bounds the work. Every term only grows along the path, so a row can be dropped as soon
    as what is known is certainly above its limit: the chord lengths (the spline passes through the knots,
    so it is at least that long), then the length and the dynamic excess, then, at its first intrusion,
    the infeasibility offset. Such a row gets cost ``inf`` and complete 0 (its other columns are partial);
    every other row is evaluated exactly as with an ``inf`` limit. The clearance pass, the dearest, runs last.
    """
    spacing = params[P_SPACING]
    max_per_segment = int(params[P_MAX_PER_SEGMENT])
    cell_m = params[P_CELL]
    nx = int(params[P_NX])
    ny = int(params[P_NY])
    size_x, size_y, size_z = params[P_SIZE_X], params[P_SIZE_Y], params[P_SIZE_Z]
    clearance, floor, influence = params[P_CLEARANCE], params[P_FLOOR], params[P_INFLUENCE]
    sample_margin, v_max, tilt_max_rad = params[P_SAMPLE_MARGIN], params[P_V_MAX], params[P_TILT_MAX]
    gravity, w_dyn, w_geo = params[P_GRAVITY], params[P_W_DYNAMIC], params[P_W_GEOMETRIC]
    max_length = params[P_MAX_LENGTH]
    tan_tilt = math.tan(tilt_max_rad)
    tan2 = tan_tilt * tan_tilt
    vv = v_max * v_max
    p_count = x.shape[0]
    n = x.shape[1] // 3 + 2
    total = n - 1
    out = np.empty((7, p_count))
    sentinel = table.shape[0] - 1
    width = cells.shape[1]
    y = np.empty((n, 3))
    h = np.empty(total)
    rest = np.empty(n)  # rest[i]: chord length from knot i to the goal
    m = np.zeros((n, 3))
    c = np.empty(max(n - 2, 1))
    d = np.empty((max(n - 2, 1), 3))
    slope = np.empty((total, 3))
    cap = total * max_per_segment + 1
    px_ = np.empty(cap)
    py_ = np.empty(cap)
    pz_ = np.empty(cap)
    step = np.empty(cap)  # step[q]: distance from sample q - 1 to sample q
    intr = np.empty(cap)
    for p in range(p_count):
        for a in range(3):
            y[0, a] = start[a]
            y[n - 1, a] = goal[a]
        for i in range(1, n - 1):
            for a in range(3):
                y[i, a] = x[p, 3 * (i - 1) + a]
        for i in range(total):
            dx = y[i + 1, 0] - y[i, 0]
            dy = y[i + 1, 1] - y[i, 1]
            dz = y[i + 1, 2] - y[i, 2]
            h[i] = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-6)
            slope[i, 0] = dx / h[i]
            slope[i, 1] = dy / h[i]
            slope[i, 2] = dz / h[i]
        rest[n - 1] = 0.0
        for i in range(n - 2, -1, -1):
            rest[i] = rest[i + 1] + h[i]
        # give up only when certainly above the limit (the rounding of the sums stays far below this slack)
        give_up = limit[p] + 1e-9 * (1.0 + abs(limit[p]))
        if rest[0] > give_up:
            out[OUT_COST, p] = np.inf
            out[OUT_LENGTH, p] = rest[0]
            out[OUT_VIOLATION, p] = 0.0
            out[OUT_VIOLATED, p] = 0.0
            out[OUT_DYNAMIC, p] = 0.0
            out[OUT_MIN_MARGIN, p] = np.inf
            out[OUT_COMPLETE, p] = 0.0
            continue
        # natural spline second derivatives (Thomas algorithm)
        for a in range(3):
            m[0, a] = 0.0
            m[n - 1, a] = 0.0
        k = n - 2
        if k > 0:
            diag0 = 2.0 * (h[0] + h[1])
            c[0] = h[1] / diag0
            for a in range(3):
                d[0, a] = 6.0 * (slope[1, a] - slope[0, a]) / diag0
            for i in range(1, k):
                denom = 2.0 * (h[i] + h[i + 1]) - h[i] * c[i - 1]
                c[i] = h[i + 1] / denom
                for a in range(3):
                    d[i, a] = (6.0 * (slope[i + 1, a] - slope[i, a]) - h[i] * d[i - 1, a]) / denom
            for a in range(3):
                m[k, a] = d[k - 1, a]
            for i in range(k - 2, -1, -1):
                for a in range(3):
                    m[i + 1, a] = d[i, a] - c[i] * m[i + 2, a]
        # pass 1: position of every sample, segment by segment (branch-free: these loops vectorise), and the
        # speed and tilt excess of the timed spline, integrated over each segment at three Gauss-Legendre nodes
        n_samples = 0
        dynamic = 0.0
        for i in range(total):
            hi = h[i]
            per_segment = min(max(int(math.ceil(_control_polygon_length(y, m, slope, hi, i) / spacing)), 2),
                              max_per_segment)
            count = per_segment + 1 if i == total - 1 else per_segment
            inv = 1.0 / per_segment
            y0x, y0y, y0z = y[i, 0], y[i, 1], y[i, 2]
            y1x, y1y, y1z = y[i + 1, 0], y[i + 1, 1], y[i + 1, 2]
            m0x, m0y, m0z = m[i, 0], m[i, 1], m[i, 2]
            m1x, m1y, m1z = m[i + 1, 0], m[i + 1, 1], m[i + 1, 2]
            s0x, s0y, s0z = slope[i, 0], slope[i, 1], slope[i, 2]
            h6 = hi * hi / 6.0
            hh = hi / 6.0
            for j in range(count):
                u = j * inv
                w = 1.0 - u
                f0 = h6 * (w * w * w - w)
                f1 = h6 * (u * u * u - u)
                q = n_samples + j
                px_[q] = y0x * w + y1x * u + m0x * f0 + m1x * f1
                py_[q] = y0y * w + y1y * u + m0y * f0 + m1y * f1
                pz_[q] = y0z * w + y1z * u + m0z * f0 + m1z * f1
            n_samples += count
            for k in range(3):
                u = GL_U[k]
                w = 1.0 - u
                g0 = hh * (1.0 - 3.0 * w * w)
                g1 = hh * (3.0 * u * u - 1.0)
                vx = s0x + m0x * g0 + m1x * g1
                vy = s0y + m0y * g0 + m1y * g1
                vz = s0z + m0z * g0 + m1z * g1
                ax = (m0x * w + m1x * u) * vv
                ay = (m0y * w + m1y * u) * vv
                az = (m0z * w + m1z * u) * vv
                speed = math.sqrt(vx * vx + vy * vy + vz * vz)  # |dp/ds|: ds = speed * h du
                excess = max(speed - 1.0, 0.0) * v_max
                a2 = ax * ax + ay * ay
                au = max(gravity + az, 1e-3)
                if a2 > tan2 * au * au:  # the seed's Eq. 19 over the tilt limit
                    excess += math.atan2(math.sqrt(a2), au) - tilt_max_rad
                dynamic += GL_W[k] * excess * speed * hi
        # pass 2: the length of the samples' polyline
        step[0] = 0.0
        length = 0.0
        for q in range(1, n_samples):
            ex = px_[q] - px_[q - 1]
            ey = py_[q] - py_[q - 1]
            ez = pz_[q] - pz_[q - 1]
            st = math.sqrt(ex * ex + ey * ey + ez * ez)
            step[q] = st
            length += st
        violated = length > max_length
        low = length + w_dyn * dynamic
        offset_in = violated or low >= max_length
        if offset_in:
            low += max_length
        complete = not (low > give_up)
        violation2 = 0.0
        min_margin = np.inf
        if complete:
            # pass 3: clearance of every sample: walls, then the obstacles of its broad-phase cell
            for q in range(n_samples):
                px, py, pz = px_[q], py_[q], pz_[q]
                wall = min(min(px, size_x - px), min(py, size_y - py)) - clearance
                wall = min(wall, min(size_z - pz - clearance, pz - floor))
                ix = min(max(int(px / cell_m), 0), nx - 1) if px > 0.0 else 0
                iy = min(max(int(py / cell_m), 0), ny - 1) if py > 0.0 else 0
                cell = ix * ny + iy
                # Inlined on purpose (same maths as _obstacle_distance): a call per sample, even inlined by
                # numba, passes the arrays with reference counting and measured 2x slower for the whole kernel.
                od = influence
                for kk in range(width):
                    jo = cells[cell, kk]
                    if jo == sentinel:
                        break
                    dv = max(table[jo, T_BASE] - pz, pz - table[jo, T_TOP])
                    if dv >= od:
                        continue  # the vertical gap alone is at least the nearest so far
                    ddx = px - table[jo, T_CX]
                    ddy = py - table[jo, T_CY]
                    if table[jo, T_KIND] > 0.5:
                        cos_yaw, sin_yaw = table[jo, T_COS], table[jo, T_SIN]
                        qx = abs(cos_yaw * ddx + sin_yaw * ddy) - table[jo, T_HX]
                        qy = abs(-sin_yaw * ddx + cos_yaw * ddy) - table[jo, T_HY]
                        if max(qx, qy) >= od:
                            continue  # a box is at least its largest axis gap away
                        ox = max(qx, 0.0)
                        oy = max(qy, 0.0)
                        dh = math.sqrt(ox * ox + oy * oy) + min(max(qx, qy), 0.0)
                    else:
                        r2 = ddx * ddx + ddy * ddy
                        reach = table[jo, T_HX] + od
                        if r2 >= reach * reach:
                            continue
                        dh = math.sqrt(r2) - table[jo, T_HX]
                    oh = max(dh, 0.0)
                    ov = max(dv, 0.0)
                    dd = math.sqrt(oh * oh + ov * ov) + min(max(dh, dv), 0.0)
                    if dd < od:
                        od = dd
                margin = min(wall, od - clearance)
                min_margin = min(min_margin, margin)
                into = sample_margin - margin
                intr[q] = max(into, 0.0)
                if into > 0.0 and not violated:
                    violated = True
                    if not offset_in and low + max_length > give_up:  # the offset alone puts it over
                        complete = False
                        break
            if complete:
                for q in range(1, n_samples):
                    violation2 += step[q] * (intr[q] + intr[q - 1])
        violation = 0.5 * violation2
        cost = length + w_dyn * dynamic
        if violated or cost >= max_length:
            cost += max_length + w_geo * violation
        out[OUT_COST, p] = cost if complete else np.inf
        out[OUT_LENGTH, p] = length
        out[OUT_VIOLATION, p] = violation
        out[OUT_VIOLATED, p] = 1.0 if violated else 0.0
        out[OUT_DYNAMIC, p] = dynamic
        out[OUT_MIN_MARGIN, p] = min_margin
        out[OUT_COMPLETE, p] = 1.0 if complete else 0.0
    return out


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def point_margin(px, py, pz, cells, nx, ny, cell_m, kind, cx, cy, cyaw, syaw, hx, hy, base, top, size_x, size_y,
                 size_z, clearance, floor, influence):
    """Clearance margin of one point (the broad-phase query of :meth:`ClearanceField.margin`)."""
    wall = min(min(px, size_x - px), min(py, size_y - py)) - clearance
    wall = min(wall, min(size_z - pz - clearance, pz - floor))
    ix = min(max(int(px / cell_m), 0), nx - 1) if px > 0.0 else 0
    iy = min(max(int(py / cell_m), 0), ny - 1) if py > 0.0 else 0
    od = _obstacle_distance(px, py, pz, ix * ny + iy, cells, kind, cx, cy, cyaw, syaw, hx, hy, base, top,
                            kind.shape[0] - 1, influence)
    return min(wall, od - clearance)


@njit(cache=True, nogil=True, error_model="numpy")
def margins(points, cells, nx, ny, cell_m, kind, cx, cy, cyaw, syaw, hx, hy, base, top, size_x, size_y,
            size_z, clearance, floor, influence):
    """Clearance margin of each point of ``points`` (N, 3)."""
    out = np.empty(points.shape[0])
    for q in range(points.shape[0]):
        out[q] = point_margin(points[q, 0], points[q, 1], points[q, 2], cells, nx, ny, cell_m, kind, cx, cy, cyaw,
                              syaw, hx, hy, base, top, size_x, size_y, size_z, clearance, floor, influence)
    return out
