// The end speed at which a step crosses a limit (the engine's full load, the road loads of a roll):
// a bracketed root finder on a smooth signed margin, in place of a fixed-count bisection on the
// yes/no test. Within one gear the margin (say engine torque minus full-load torque) is nearly
// linear in the end speed: the acceleration term dominates, the full-load curve and the loss maps
// bend it little over a step. So the search starts with secant steps from the rejected end (the
// wished speed), aimed a hair inside the limit, and usually lands on the accepted side, at the limit
// within its tolerance, in two or three evaluations; then regula falsi with the Illinois
// modification inside the bracket, with a bisection step whenever a step fails to halve it.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

namespace hes {

struct BoundarySearch {
    double speed_tol = 1e-9;   // stop when the bracket is narrower (m/s)
    double margin_tol = 0;     // or when the accepted side's margin is within this of the limit
    double first_step = 1e-3;  // the secant's second point below the rejected end (m/s)
    double first_point = std::numeric_limits<double>::quiet_NaN();  // or this point, where given inside
    int max_evaluations = 60;  // a bound only: bisection alone needs about 35 for 1e-9 of 20 m/s
};

// One regula falsi step with the Illinois modification, for a root bracketed by f(lo) < 0 <
// f(hi): x (value fx) replaces the bound on its side; when the same side is replaced twice in a
// row, the other bound's value is halved, so the bracket closes from both ends.
inline void illinois_step(double x, double fx, double& lo, double& f_lo, double& hi, double& f_hi, int& side) {
    if (fx < 0) {
        lo = x, f_lo = fx;
        if (side == -1) f_hi *= 0.5;
        side = -1;
    } else {
        hi = x, f_hi = fx;
        if (side == 1) f_lo *= 0.5;
        side = 1;
    }
}

// The highest accepted end speed in [lo, hi] where f(x) < 0 means accepted (within the limit) and
// f(x) > 0 rejected; f(hi) = f_hi > 0 is known, lo is taken as accepted; f_lo is f(lo) < 0 where
// known, else NaN, and then f(lo) is asked for only if the search needs it. Every evaluation lies
// inside the current bracket, so an accepted x is always the new lo: the caller keeps the point of
// its last accepted evaluation. Returns lo.
template <class F>
double find_boundary(F&& f, double lo, double f_lo, double hi, double f_hi, const BoundarySearch& s) {
    int evals = 0;
    bool have_f_lo = f_lo == f_lo;
    auto done = [&] { return hi - lo <= s.speed_tol || (have_f_lo && f_lo >= -s.margin_tol) || evals >= s.max_evaluations; };
    // Secant steps from the rejected end, aimed a little past the limit (by half the margin
    // tolerance, or 1e-5 of the present margin where that is more) so that a curved margin,
    // approached from one side, is still crossed and bracketed.
    double xa = hi, fa = f_hi, xb = s.first_point > lo && s.first_point < hi ? s.first_point : hi - s.first_step;
    for (int it = 0; it < 4 && xb > lo && xb < hi; ++it) {
        const double fb = f(xb);
        ++evals;
        if (fb < 0) {
            lo = xb, f_lo = fb, have_f_lo = true;
            break;
        }
        hi = xb, f_hi = fb;
        if (!(fb < fa) || done()) break;  // not falling towards the limit: leave it to the bracket
        const double aim = -std::max(0.5 * s.margin_tol, 1e-5 * fb);
        const double xc = xb - (fb - aim) * (xb - xa) / (fb - fa);
        xa = xb, fa = fb, xb = xc;
    }
    // Regula falsi (Illinois) in [lo, hi]; a bisection step whenever three steps have not halved it.
    int side = 0, window = 0;
    double width = hi - lo;
    while (!done()) {
        if (!have_f_lo) {
            f_lo = f(lo);
            ++evals;
            have_f_lo = true;
            if (!(f_lo < 0)) break;  // lo is not accepted after all: the caller's lo stands
            continue;
        }
        double x = hi - f_hi * (hi - lo) / (f_hi - f_lo);
        if (++window > 3) {
            if (hi - lo > 0.5 * width) x = 0.5 * (lo + hi), side = 0;
            window = 0, width = hi - lo;
        }
        if (!std::isfinite(x)) x = 0.5 * (lo + hi), side = 0;
        // A step onto or closer to a bound than half the tolerance (the root lies next to it):
        // half the tolerance inside instead, which ends the search when the root is there.
        x = std::min(std::max(x, lo + 0.5 * s.speed_tol), hi - 0.5 * s.speed_tol);
        const double fx = f(x);
        ++evals;
        illinois_step(x, fx, lo, f_lo, hi, f_hi, side);
    }
    return lo;
}

}  // namespace hes
