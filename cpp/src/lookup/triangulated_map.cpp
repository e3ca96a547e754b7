#include "hes/lookup/triangulated_map.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <utility>

#include "hes/error.hpp"

namespace hes {
namespace {

// ---------------------------------------------------------------------------------------------
// Geometric predicates. Bowyer–Watson only yields a valid triangulation when the orientation and
// in-circle signs are mutually consistent, and map grids make exact ties (collinear rows,
// cocircular cell corners) the normal case rather than the exception. So each predicate is
// evaluated in double with a forward error bound (the bounds of Shewchuk's stage-A filters), and
// only when that cannot decide the sign it is evaluated exactly.

struct Pt {
    double x, y;
};

// An exact number held as a sum of doubles whose mantissas do not overlap, smallest magnitude
// first, zero terms dropped; its sign is the sign of the last (largest) term.
using Expansion = std::vector<double>;

// sum + err == a + b exactly (Knuth's two-sum; needs strict IEEE double evaluation).
void two_sum(double a, double b, double& sum, double& err) {
    sum = a + b;
    const double b_part = sum - a;
    const double a_part = sum - b_part;
    err = (a - a_part) + (b - b_part);
}

// e += b exactly: the running sum is carried up through the terms, the rounding errors stay.
void accumulate(Expansion& e, double b) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < e.size(); ++i) {
        double sum, err;
        two_sum(b, e[i], sum, err);
        if (err != 0.0) e[kept++] = err;
        b = sum;
    }
    e.resize(kept);
    if (b != 0.0) e.push_back(b);
}

Expansion difference(double a, double b) {
    Expansion e;
    accumulate(e, a);
    accumulate(e, -b);
    return e;
}

Expansion product(const Expansion& e, const Expansion& f) {
    Expansion r;
    for (double a : e)
        for (double b : f) {
            const double p = a * b;
            accumulate(r, std::fma(a, b, -p));  // the exact rounding error of a*b
            accumulate(r, p);
        }
    return r;
}

Expansion plus(Expansion e, const Expansion& f, double sign = 1.0) {
    for (double b : f) accumulate(e, sign * b);
    return e;
}

// Sum of the terms, smallest first: accurate to about one rounding and never of the wrong sign.
double approximate(const Expansion& e) {
    double v = 0.0;
    for (double t : e) v += t;
    return v;
}

// Twice the signed area of (a, b, q) in double-double arithmetic (about 106 bits), for barycentric
// coordinates inside slivers, where the double formula cancels away all digits.
double orientation_dd(double ax, double ay, double bx, double by, double qx, double qy) {
    struct DD {
        double hi, lo;
    };
    auto diff = [](double a, double b) {
        DD d;
        two_sum(a, -b, d.hi, d.lo);
        return d;
    };
    auto mul = [](DD a, DD b) {
        const double p = a.hi * b.hi;
        return DD{p, std::fma(a.hi, b.hi, -p) + (a.hi * b.lo + a.lo * b.hi)};
    };
    const DD left = mul(diff(ax, qx), diff(by, qy)), right = mul(diff(ay, qy), diff(bx, qx));
    double s, t;
    two_sum(left.hi, -right.hi, s, t);
    return s + (t + (left.lo - right.lo));
}

// Twice the signed area of (a, b, c): > 0 counter-clockwise, 0 collinear (sign exact).
double orientation(const Pt& a, const Pt& b, const Pt& c) {
    const double left = (a.x - c.x) * (b.y - c.y);
    const double right = (a.y - c.y) * (b.x - c.x);
    const double det = left - right;
    if (std::fabs(det) > 3.4e-16 * (std::fabs(left) + std::fabs(right))) return det;
    return approximate(plus(product(difference(a.x, c.x), difference(b.y, c.y)),
                            product(difference(a.y, c.y), difference(b.x, c.x)), -1.0));
}

// > 0 when d is strictly inside the circle through the counter-clockwise a, b, c; 0 on it.
double in_circle(const Pt& a, const Pt& b, const Pt& c, const Pt& d) {
    const double adx = a.x - d.x, ady = a.y - d.y, bdx = b.x - d.x, bdy = b.y - d.y;
    const double cdx = c.x - d.x, cdy = c.y - d.y;
    const double bc1 = bdx * cdy, bc2 = cdx * bdy, ca1 = cdx * ady, ca2 = adx * cdy;
    const double ab1 = adx * bdy, ab2 = bdx * ady;
    const double alift = adx * adx + ady * ady, blift = bdx * bdx + bdy * bdy, clift = cdx * cdx + cdy * cdy;
    const double det = alift * (bc1 - bc2) + blift * (ca1 - ca2) + clift * (ab1 - ab2);
    const double permanent = (std::fabs(bc1) + std::fabs(bc2)) * alift + (std::fabs(ca1) + std::fabs(ca2)) * blift +
                             (std::fabs(ab1) + std::fabs(ab2)) * clift;
    if (std::fabs(det) > 1.2e-15 * permanent) return det;

    const Expansion ex = difference(a.x, d.x), ey = difference(a.y, d.y);
    const Expansion fx = difference(b.x, d.x), fy = difference(b.y, d.y);
    const Expansion gx = difference(c.x, d.x), gy = difference(c.y, d.y);
    auto cross = [](const Expansion& ux, const Expansion& uy, const Expansion& vx, const Expansion& vy) {
        return plus(product(ux, vy), product(uy, vx), -1.0);
    };
    auto lift = [](const Expansion& ux, const Expansion& uy) { return plus(product(ux, ux), product(uy, uy)); };
    const Expansion total = plus(plus(product(lift(ex, ey), cross(fx, fy, gx, gy)),
                                      product(lift(fx, fy), cross(gx, gy, ex, ey))),
                                 product(lift(gx, gy), cross(ex, ey, fx, fy)));
    return approximate(total);
}

// ---------------------------------------------------------------------------------------------
// Incremental Delaunay triangulation with a super-triangle.

constexpr int kNone = -1;
int next(int i) { return i == 2 ? 0 : i + 1; }
int prev(int i) { return i == 0 ? 2 : i - 1; }

// Counter-clockwise vertices; n[i] is the triangle across the edge opposite v[i] (v[i+1] -> v[i+2]).
struct Triangle {
    int v[3];
    int n[3];
};

class Triangulator {
public:
    // `pts` are the real points followed by the three super-triangle vertices (counter-clockwise).
    explicit Triangulator(std::vector<Pt> pts) : pts_(std::move(pts)), real_(static_cast<int>(pts_.size()) - 3) {
        tris_.push_back({{real_, real_ + 1, real_ + 2}, {kNone, kNone, kNone}});
        alive_.push_back(1);
        tested_.push_back(0);
        in_cavity_.push_back(0);
        fresh_.push_back(0);
    }

    // Bowyer–Watson step: remove the triangles whose circumcircle strictly contains p (a cocircular
    // point leaves the triangle in place, as VECTO's strict test does) and fan p to the cavity rim.
    void insert(int p) {
        const int start = locate(p);
        ++stamp_;
        cavity_.assign(1, start);
        tested_[start] = stamp_;
        in_cavity_[start] = 1;
        for (std::size_t k = 0; k < cavity_.size(); ++k)
            for (int i = 0; i < 3; ++i) {
                const int nb = tris_[cavity_[k]].n[i];
                if (nb == kNone || tested_[nb] == stamp_) continue;
                tested_[nb] = stamp_;
                if (circle_contains(nb, p)) {
                    in_cavity_[nb] = 1;
                    cavity_.push_back(nb);
                }
            }

        rim_.clear();
        for (int c : cavity_)
            for (int i = 0; i < 3; ++i) {
                const int nb = tris_[c].n[i];
                if (nb != kNone && in_cavity_[nb]) continue;
                rim_.push_back({tris_[c].v[next(i)], tris_[c].v[prev(i)], nb, nb == kNone ? 0 : slot_of(nb, c), 0});
            }
        for (int c : cavity_) {
            in_cavity_[c] = 0;
            alive_[c] = 0;
            free_.push_back(c);
        }
        // New triangle k is (a_k, b_k, p); its edge b_k -> p is shared with the one whose a is b_k.
        for (Rim& r : rim_) {
            r.id = new_slot();
            tris_[r.id] = {{r.a, r.b, p}, {kNone, kNone, r.outside}};
            if (r.outside != kNone) tris_[r.outside].n[r.outside_slot] = r.id;
        }
        for (const Rim& r : rim_)
            for (const Rim& s : rim_)
                if (s.a == r.b) {
                    tris_[r.id].n[0] = s.id;
                    tris_[s.id].n[1] = r.id;
                    break;
                }
        last_ = rim_.front().id;
    }

    // Makes the hull edge p -> q an edge of the triangulation by flipping the edges that cross it
    // (Sloan's edge recovery). Needed because the super vertices are not infinitely far: when a
    // point lies just inside a hull edge, the circle through it and the edge's ends is so large
    // that it holds a super vertex, so the sliver over that edge never becomes a triangle and,
    // once the super triangles are dropped, part of the hull would have no value.
    void recover_edge(int p, int q) {
        if (find_edge(p, q).first != kNone) return;
        std::deque<std::pair<int, int>> crossing;
        for (std::size_t t = 0; t < tris_.size(); ++t)
            for (int i = 0; alive_[t] && i < 3; ++i) {
                const int u = tris_[t].v[next(i)], w = tris_[t].v[prev(i)];
                if (u < w && crosses(p, q, u, w)) crossing.emplace_back(u, w);
            }
        for (std::size_t guard = 0; !crossing.empty(); ++guard) {
            if (guard > 1000000) throw std::logic_error("TriangulatedMap: hull edge recovery does not terminate");
            const auto [u, w] = crossing.front();
            crossing.pop_front();
            const auto [t, i] = find_edge(u, w);
            const int a = tris_[t].v[i], b = opposite(t, i);
            if (orientation(pts_[a], pts_[u], pts_[b]) > 0 && orientation(pts_[b], pts_[w], pts_[a]) > 0) {
                fresh_[t] = fresh_[tris_[t].n[i]] = 1;
                flip(t, i);
                if (crosses(p, q, a, b)) crossing.emplace_back(a, b);
            } else {
                crossing.emplace_back(u, w);  // not flippable yet; other flips will make it so
            }
        }
    }

    // Drops every triangle with a super vertex, then restores the Delaunay property where edge
    // recovery changed triangles (the untouched ones already have empty circumcircles, so only
    // edges of changed triangles can need a flip).
    void finish() {
        std::vector<int> new_index(tris_.size(), kNone);
        std::vector<Triangle> kept;
        std::vector<char> kept_fresh;
        for (std::size_t t = 0; t < tris_.size(); ++t) {
            const Triangle& tr = tris_[t];
            if (!alive_[t] || tr.v[0] >= real_ || tr.v[1] >= real_ || tr.v[2] >= real_) continue;
            new_index[t] = static_cast<int>(kept.size());
            kept.push_back(tr);
            kept_fresh.push_back(fresh_[t]);
        }
        for (Triangle& tr : kept)
            for (int& nb : tr.n) nb = nb == kNone ? kNone : new_index[nb];
        tris_ = std::move(kept);
        fresh_ = std::move(kept_fresh);
        alive_.assign(tris_.size(), 1);

        for (bool changed = true; changed;) {  // Lawson flips; terminates with a strict test
            changed = false;
            for (int t = 0; t < static_cast<int>(tris_.size()); ++t)
                for (int i = 0; fresh_[t] && i < 3; ++i) {
                    const int nb = tris_[t].n[i];
                    if (nb == kNone || !circle_contains(t, opposite(t, i))) continue;
                    fresh_[nb] = 1;
                    flip(t, i);
                    changed = true;
                }
        }
    }

    const std::vector<Triangle>& triangles() const { return tris_; }

private:
    struct Rim {
        int a, b;          // cavity edge a -> b, p on its left
        int outside;       // triangle beyond it, kept
        int outside_slot;  // index in outside.n that pointed into the cavity
        int id;            // new triangle (a, b, p)
    };

    bool circle_contains(int t, int p) const {
        const Triangle& tr = tris_[t];
        return in_circle(pts_[tr.v[0]], pts_[tr.v[1]], pts_[tr.v[2]], pts_[p]) > 0;
    }

    // A triangle whose closed area holds p: walk towards p, scan if the walk cycles.
    int locate(int p) const {
        int t = last_;
        for (std::size_t steps = 0; steps < tris_.size(); ++steps) {
            const Triangle& tr = tris_[t];
            int across = kNone;
            for (int i = 0; i < 3 && across == kNone; ++i)
                if (orientation(pts_[tr.v[next(i)]], pts_[tr.v[prev(i)]], pts_[p]) < 0) across = tr.n[i];
            if (across == kNone) return t;
            t = across;
        }
        for (std::size_t s = 0; s < tris_.size(); ++s) {
            const Triangle& tr = tris_[s];
            if (alive_[s] && orientation(pts_[tr.v[0]], pts_[tr.v[1]], pts_[p]) >= 0 &&
                orientation(pts_[tr.v[1]], pts_[tr.v[2]], pts_[p]) >= 0 &&
                orientation(pts_[tr.v[2]], pts_[tr.v[0]], pts_[p]) >= 0)
                return static_cast<int>(s);
        }
        throw std::logic_error("TriangulatedMap: point outside the super-triangle");
    }

    int new_slot() {
        int id;
        if (!free_.empty()) {
            id = free_.back();
            free_.pop_back();
        } else {
            id = static_cast<int>(tris_.size());
            tris_.emplace_back();
            tested_.push_back(0);
            in_cavity_.push_back(0);
            fresh_.push_back(0);
            alive_.push_back(0);
        }
        alive_[id] = 1;
        return id;
    }

    int slot_of(int t, int neighbour) const {
        const Triangle& tr = tris_[t];
        return tr.n[0] == neighbour ? 0 : tr.n[1] == neighbour ? 1 : 2;
    }
    // The vertex of the neighbour across edge i of t that is not on that edge.
    int opposite(int t, int i) const {
        const int nb = tris_[t].n[i];
        return tris_[nb].v[slot_of(nb, t)];
    }

    std::pair<int, int> find_edge(int u, int w) const {
        for (std::size_t t = 0; t < tris_.size(); ++t)
            for (int i = 0; alive_[t] && i < 3; ++i)
                if (tris_[t].v[next(i)] == u && tris_[t].v[prev(i)] == w) return {static_cast<int>(t), i};
        return {kNone, 0};
    }

    // Segments p-q and u-w cross at a point inside both.
    bool crosses(int p, int q, int u, int w) const {
        auto opposite_sides = [](double s, double t) { return (s > 0 && t < 0) || (s < 0 && t > 0); };
        return opposite_sides(orientation(pts_[p], pts_[q], pts_[u]), orientation(pts_[p], pts_[q], pts_[w])) &&
               opposite_sides(orientation(pts_[u], pts_[w], pts_[p]), orientation(pts_[u], pts_[w], pts_[q]));
    }

    // Replaces the edge u -> w (opposite v[i] = a of t) of the convex quad a, u, b, w by a -> b.
    void flip(int t, int i) {
        const int t2 = tris_[t].n[i];
        const int j = slot_of(t2, t);
        const Triangle A = tris_[t], B = tris_[t2];
        const int a = A.v[i], u = A.v[next(i)], w = A.v[prev(i)], b = B.v[j];
        const int across_wa = A.n[next(i)], across_au = A.n[prev(i)];
        const int across_ub = B.n[next(j)], across_bw = B.n[prev(j)];
        tris_[t] = {{a, u, b}, {across_ub, t2, across_au}};
        tris_[t2] = {{b, w, a}, {across_wa, t, across_bw}};
        if (across_ub != kNone) tris_[across_ub].n[slot_of(across_ub, t2)] = t;
        if (across_wa != kNone) tris_[across_wa].n[slot_of(across_wa, t)] = t2;
    }

    std::vector<Pt> pts_;
    int real_;
    std::vector<Triangle> tris_;
    std::vector<char> alive_, in_cavity_, fresh_;
    std::vector<unsigned> tested_;
    unsigned stamp_ = 0;
    std::vector<int> free_, cavity_;
    std::vector<Rim> rim_;
    int last_ = 0;
};

// Convex hull, counter-clockwise, keeping the points that lie on hull edges (monotone chain over
// points sorted by x then y), so that no hull edge passes through a point.
std::vector<int> hull_with_edge_points(const std::vector<Pt>& pts, const std::vector<int>& sorted) {
    std::vector<int> h;
    auto right_turn = [&](int c) {
        return orientation(pts[h[h.size() - 2]], pts[h.back()], pts[c]) < 0;
    };
    for (int c : sorted) {
        while (h.size() >= 2 && right_turn(c)) h.pop_back();
        h.push_back(c);
    }
    const std::size_t lower = h.size();
    for (auto it = sorted.rbegin() + 1; it != sorted.rend(); ++it) {
        while (h.size() > lower && right_turn(*it)) h.pop_back();
        h.push_back(*it);
    }
    h.pop_back();  // the first point again
    return h;
}

constexpr double kTolerance = 1e-6;  // VECTO's barycentric slack for the second search

}  // namespace

TriangulatedMap::TriangulatedMap(const std::vector<double>& x, const std::vector<double>& y,
                                 const std::vector<double>& z, const std::string& field) {
    const std::size_t n = x.size();
    if (y.size() != n || z.size() != n)
        throw InputError(field, "columns differ in length (" + std::to_string(n) + ", " + std::to_string(y.size()) +
                                    ", " + std::to_string(z.size()) + ")");
    if (n < 3) throw InputError(field, "needs at least 3 points, has " + std::to_string(n));
    if (n > static_cast<std::size_t>(std::numeric_limits<int>::max() / 8))
        throw InputError(field, "too many points (" + std::to_string(n) + ")");
    std::vector<Pt> pts(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(x[i]) || !std::isfinite(y[i]) || !std::isfinite(z[i]))
            throw InputError(field, "value is not finite, point " + std::to_string(i));
        pts[i] = {x[i], y[i]};
    }
    std::vector<int> sorted(n);
    std::iota(sorted.begin(), sorted.end(), 0);
    std::sort(sorted.begin(), sorted.end(), [&](int a, int b) {
        return pts[a].x != pts[b].x ? pts[a].x < pts[b].x : pts[a].y != pts[b].y ? pts[a].y < pts[b].y : a < b;
    });
    for (std::size_t k = 1; k < n; ++k) {
        const int a = sorted[k - 1], b = sorted[k];
        if (pts[a].x == pts[b].x && pts[a].y == pts[b].y)
            throw InputError(field, "duplicate point " + std::to_string(b) + " (same x and y as point " +
                                        std::to_string(a) + ")");
    }
    const Pt& first = pts[sorted.front()];
    const Pt& last = pts[sorted.back()];
    if (std::all_of(pts.begin(), pts.end(), [&](const Pt& p) { return orientation(first, last, p) == 0; }))
        throw InputError(field, "all points are collinear");

    // Super-triangle: equilateral, centred on the bounding box, its incircle 100x the box extent,
    // so that its vertices are far from every circle through three real points that matters.
    const auto [x_lo, x_hi] = std::minmax_element(x.begin(), x.end());
    const auto [y_lo, y_hi] = std::minmax_element(y.begin(), y.end());
    const double cx = 0.5 * (*x_lo + *x_hi), cy = 0.5 * (*y_lo + *y_hi);
    const double r = 100.0 * std::max(*x_hi - *x_lo, *y_hi - *y_lo);
    std::vector<Pt> all = pts;
    all.push_back({cx - std::sqrt(3.0) * r, cy - r});
    all.push_back({cx + std::sqrt(3.0) * r, cy - r});
    all.push_back({cx, cy + 2.0 * r});

    Triangulator tri(std::move(all));
    for (std::size_t i = 0; i < n; ++i) tri.insert(static_cast<int>(i));
    const std::vector<int> hull = hull_with_edge_points(pts, sorted);
    for (std::size_t k = 0; k < hull.size(); ++k) tri.recover_edge(hull[k], hull[(k + 1) % hull.size()]);
    tri.finish();

    cells_.reserve(tri.triangles().size());
    std::vector<double> rounding, max_gradient;  // per cell: bound on a coordinate's rounding error, largest |grad l|
    double acceptance_reach = 0;  // how far outside any triangle rounding lets its computed coordinates all be >= 0
    for (const Triangle& t : tri.triangles()) {
        const Pt &p0 = pts[t.v[0]], &p1 = pts[t.v[1]], &p2 = pts[t.v[2]];
        const double e1x = p1.x - p0.x, e1y = p1.y - p0.y, e2x = p2.x - p0.x, e2y = p2.y - p0.y;
        // Twice the area, accurate even for slivers (the filtered predicate is only sign-exact).
        const double det = orientation_dd(p1.x, p1.y, p2.x, p2.y, p0.x, p0.y);
        Cell c;
        c.x0 = p0.x;
        c.y0 = p0.y;
        c.z0 = z[t.v[0]];
        c.b11 = e2y / det;
        c.b12 = -e2x / det;
        c.b21 = -e1y / det;
        c.b22 = e1x / det;
        c.dz1 = z[t.v[1]] - c.z0;
        c.dz2 = z[t.v[2]] - c.z0;
        for (int i = 0; i < 3; ++i) c.neighbour[i] = t.n[i];
        // Rounding error of the coordinates from the transform, in units of one rounding: above
        // ~1e3 (a 1e-13 error) the triangle is treated as a sliver.
        const double w = std::max(std::fabs(e1x), std::fabs(e2x)), h = std::max(std::fabs(e1y), std::fabs(e2y));
        const double amplification = std::max(std::fabs(c.b11) * w + std::fabs(c.b12) * h,
                                              std::fabs(c.b21) * w + std::fabs(c.b22) * h);
        c.sliver = -1;
        if (amplification > 1e3) {
            c.sliver = static_cast<std::int32_t>(slivers_.size());
            slivers_.push_back({{p0.x, p1.x, p2.x}, {p0.y, p1.y, p2.y}, {z[t.v[0]], z[t.v[1]], z[t.v[2]]}, det});
        }
        c.robust = std::numeric_limits<double>::infinity();
        cells_.push_back(c);
        // The tolerant region of a triangle is the triangle scaled by 1 + 3e-6 about its centroid,
        // so it reaches at most 2e-6 of the triangle's diameter beyond it.
        const double diameter = std::max({std::hypot(e1x, e1y), std::hypot(e2x, e2y),
                                          std::hypot(p2.x - p1.x, p2.y - p1.y)});
        tolerance_reach_ = std::max(tolerance_reach_, 3.0 * kTolerance * diameter);
        // For a point near the triangle, l1 = b11*dx + b12*dy carries at most about 6 roundings of
        // |b11 dx| + |b12 dy| <= amplification, l0 = 1 - l1 - l2 both errors and two more roundings;
        // 16x that (and 1e-12 for the double-double coordinates of slivers) is a safe bound. All
        // coordinates >= -e is the triangle scaled by 1 + 3e about its centroid.
        const double e = c.sliver < 0 ? (16.0 * amplification + 8.0) * std::numeric_limits<double>::epsilon() : 1e-12;
        rounding.push_back(e);
        max_gradient.push_back(std::max({std::hypot(c.b11, c.b12), std::hypot(c.b21, c.b22),
                                         std::hypot(c.b11 + c.b21, c.b12 + c.b22)}));
        acceptance_reach = std::max(acceptance_reach, 3.0 * e * diameter);
    }
    // A point whose true coordinates in a triangle T all exceed acceptance_reach / height lies
    // farther than acceptance_reach from T's edges, so no other triangle's computed coordinates can
    // all be >= 0 there: the walk, from any cursor, ends in T (and, being inside the hull by more
    // than that, never at a hull edge). Its computed coordinates must then be at least
    // e + reach * |grad l| (the height is 1 / |grad l|); doubled for the rounding of this bound.
    for (std::size_t i = 0; i < cells_.size(); ++i)
        if (cells_[i].sliver < 0) cells_[i].robust = 2.0 * (rounding[i] + acceptance_reach * max_gradient[i]);
    build_buckets(*x_lo, *x_hi, *y_lo, *y_hi);
}

void TriangulatedMap::build_buckets(double x_lo, double x_hi, double y_lo, double y_hi) {
    // About four buckets per triangle, at most 256 x 256.
    const double side = std::ceil(std::sqrt(4.0 * static_cast<double>(cells_.size())));
    grid_nx_ = grid_ny_ = static_cast<std::int32_t>(std::min(256.0, std::max(1.0, side)));
    grid_x0_ = x_lo, grid_y0_ = y_lo, grid_x1_ = x_hi, grid_y1_ = y_hi;
    far_margin_ = 2.0 * tolerance_reach_ + 1e-9 * std::max({std::fabs(x_lo), std::fabs(x_hi), std::fabs(y_lo), std::fabs(y_hi)});
    grid_sx_ = x_hi > x_lo ? grid_nx_ / (x_hi - x_lo) : 0.0;
    grid_sy_ = y_hi > y_lo ? grid_ny_ / (y_hi - y_lo) : 0.0;
    bucket_start_.assign(static_cast<std::size_t>(grid_nx_) * static_cast<std::size_t>(grid_ny_), 0);
    std::size_t cursor = 0;
    for (std::int32_t j = 0; j < grid_ny_; ++j)
        for (std::int32_t k = 0; k < grid_nx_; ++k) {
            const std::int32_t i = j % 2 ? grid_nx_ - 1 - k : k;  // boustrophedon: short walks
            const double x = grid_x0_ + (i + 0.5) * (x_hi - x_lo) / grid_nx_;
            const double y = grid_y0_ + (j + 0.5) * (y_hi - y_lo) / grid_ny_;
            Weights b;
            walk(x, y, cursor, b);  // outside the hull: the cursor is left at a hull triangle
            bucket_start_[static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_nx_) + static_cast<std::size_t>(i)] =
                static_cast<std::int32_t>(cursor < cells_.size() ? cursor : 0);
        }
}

namespace {
// Out of line: the walk's common case, a regular triangle, stays small enough to inline.
[[gnu::noinline]] void sliver_weights(const double (&xs)[3], const double (&ys)[3], double twice_area, double x, double y,
                                      double (&l)[3]) {
    for (int i = 0; i < 3; ++i) {
        const int j = next(i), k = prev(i);
        l[i] = orientation_dd(xs[j], ys[j], xs[k], ys[k], x, y) / twice_area;
    }
}
}  // namespace

[[gnu::always_inline]] inline TriangulatedMap::Weights TriangulatedMap::weights(const Cell& c, double x, double y) const {
    Weights b;
    if (c.sliver < 0) {
        const double dx = x - c.x0, dy = y - c.y0;
        b.l[1] = c.b11 * dx + c.b12 * dy;
        b.l[2] = c.b21 * dx + c.b22 * dy;
        b.l[0] = 1.0 - b.l[1] - b.l[2];
    } else {
        const Sliver& s = slivers_[static_cast<std::size_t>(c.sliver)];
        sliver_weights(s.x, s.y, s.twice_area, x, y, b.l);
    }
    b.lowest = b.l[0] <= b.l[1] ? (b.l[0] <= b.l[2] ? 0 : 2) : (b.l[1] <= b.l[2] ? 1 : 2);
    return b;
}

std::ptrdiff_t TriangulatedMap::walk(double x, double y, std::size_t& cursor, Weights& out) const {
    if (cells_.empty() || !std::isfinite(x) || !std::isfinite(y)) return -1;
    std::size_t t = cursor < cells_.size() ? cursor : 0;
    auto scan = [&](double min_coordinate) -> std::ptrdiff_t {
        for (std::size_t s = 0; s < cells_.size(); ++s) {
            const Weights b = weights(cells_[s], x, y);
            if (b.l[b.lowest] >= min_coordinate) {
                out = b;
                return static_cast<std::ptrdiff_t>(cursor = s);
            }
        }
        return -1;
    };
    // Walk across the edge opposite the most negative coordinate. In a Delaunay triangulation this
    // reaches the containing triangle; the step limit only guards against rounding-induced cycles.
    for (std::size_t steps = 0; steps <= cells_.size(); ++steps) {
        const Cell& c = cells_[t];
        const Weights b = weights(c, x, y);
        const double lowest = b.l[b.lowest];
        if (lowest >= 0.0) {
            out = b;
            return static_cast<std::ptrdiff_t>(cursor = t);
        }
        const std::int32_t across = c.neighbour[b.lowest];
        if (across >= 0) {
            t = static_cast<std::size_t>(across);
            continue;
        }
        // Beyond a hull edge. VECTO's second, tolerant search: usually this triangle accepts a
        // point on or just outside its edge; a point farther out than any triangle's tolerance
        // reaches has no value; otherwise another triangle (near a hull vertex) may accept it.
        cursor = t;
        if (lowest >= -kTolerance) {
            out = b;
            return static_cast<std::ptrdiff_t>(t);
        }
        const double gx = b.lowest == 0 ? -(c.b11 + c.b21) : b.lowest == 1 ? c.b11 : c.b21;
        const double gy = b.lowest == 0 ? -(c.b12 + c.b22) : b.lowest == 1 ? c.b12 : c.b22;
        if (-lowest > tolerance_reach_ * std::hypot(gx, gy)) return -1;  // distance = -l / |grad l|
        return scan(-kTolerance);
    }
    const std::ptrdiff_t exact = scan(0.0);
    return exact >= 0 ? exact : scan(-kTolerance);
}

std::ptrdiff_t TriangulatedMap::locate(double x, double y, std::size_t& cursor, Weights& out) const {
    if (cells_.empty() || !std::isfinite(x) || !std::isfinite(y)) return -1;
    // Beyond the points' bounding box by twice the tolerance reach: beyond the hull as far, no value.
    if (x < grid_x0_ - far_margin_ || x > grid_x1_ + far_margin_ || y < grid_y0_ - far_margin_ || y > grid_y1_ + far_margin_)
        return -1;
    // The walk's first two steps, as the walk takes them: most lookups end here.
    const std::size_t t0 = cursor < cells_.size() ? cursor : 0;
    Weights b = weights(cells_[t0], x, y);
    if (b.l[b.lowest] >= 0.0) {
        out = b;
        return static_cast<std::ptrdiff_t>(cursor = t0);
    }
    std::int32_t across = cells_[t0].neighbour[b.lowest];
    if (across >= 0) {
        b = weights(cells_[static_cast<std::size_t>(across)], x, y);
        if (b.l[b.lowest] >= 0.0) {
            out = b;
            return static_cast<std::ptrdiff_t>(cursor = static_cast<std::size_t>(across));
        }
    }
    // A short walk from the bucket's start; its end is taken only where it is the walk's end
    // from any cursor: deep inside its triangle, or so far beyond a hull edge that no triangle's
    // tolerance reaches the point (no value). Else the walk from the cursor decides. After a
    // point without value the cursor stays at the last triangle found, where the walk would have
    // moved it to the hull triangle it crossed: the one difference the index makes, and it only
    // matters to a later point within rounding of an edge (either triangle accepts it; the walk
    // takes the first it meets, and the two values may differ in the last bit).
    const double fx = (x - grid_x0_) * grid_sx_, fy = (y - grid_y0_) * grid_sy_;
    const std::int32_t i = fx <= 0 ? 0 : fx >= grid_nx_ - 1 ? grid_nx_ - 1 : static_cast<std::int32_t>(fx);
    const std::int32_t j = fy <= 0 ? 0 : fy >= grid_ny_ - 1 ? grid_ny_ - 1 : static_cast<std::int32_t>(fy);
    std::size_t t = static_cast<std::size_t>(
        bucket_start_[static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_nx_) + static_cast<std::size_t>(i)]);
    for (int steps = 0; steps < 16; ++steps) {
        const Cell& c = cells_[t];
        b = weights(c, x, y);
        const double lowest = b.l[b.lowest];
        if (lowest >= 0.0) {
            if (lowest < c.robust) break;
            out = b;
            return static_cast<std::ptrdiff_t>(cursor = t);
        }
        across = c.neighbour[b.lowest];
        if (across < 0) {
            // Beyond this hull edge by -lowest / |grad l|: twice the tolerance reach is far out.
            double grad;
            if (c.sliver < 0) {
                grad = b.lowest == 0 ? std::hypot(c.b11 + c.b21, c.b12 + c.b22)
                                     : b.lowest == 1 ? std::hypot(c.b11, c.b12) : std::hypot(c.b21, c.b22);
            } else {  // l_i = orientation(v_j, v_k, p) / twice_area: |grad| = |v_j v_k| / |twice_area|
                const Sliver& s = slivers_[static_cast<std::size_t>(c.sliver)];
                const int j = next(b.lowest), k = prev(b.lowest);
                grad = std::hypot(s.x[k] - s.x[j], s.y[k] - s.y[j]) / std::fabs(s.twice_area);
            }
            if (-lowest > 2.0 * tolerance_reach_ * grad + 1e-9) return -1;
            break;
        }
        t = static_cast<std::size_t>(across);
    }
    return walk(x, y, cursor, out);
}

inline double TriangulatedMap::value(std::ptrdiff_t t, const Weights& b) const {
    if (t < 0) return std::numeric_limits<double>::quiet_NaN();
    const Cell& c = cells_[static_cast<std::size_t>(t)];
    if (c.sliver < 0) return c.z0 + b.l[1] * c.dz1 + b.l[2] * c.dz2;
    const Sliver& s = slivers_[static_cast<std::size_t>(c.sliver)];
    return b.l[0] * s.z[0] + b.l[1] * s.z[1] + b.l[2] * s.z[2];
}

double TriangulatedMap::operator()(double x, double y, std::size_t& cursor) const {
    Weights b;
    const std::ptrdiff_t t = locate(x, y, cursor, b);
    return value(t, b);
}

double TriangulatedMap::walk_lookup(double x, double y, std::size_t& cursor) const {
    Weights b;
    const std::ptrdiff_t t = walk(x, y, cursor, b);
    return value(t, b);
}

bool TriangulatedMap::contains(double x, double y) const {
    std::size_t cursor = 0;
    Weights b;
    return locate(x, y, cursor, b) >= 0;
}

}  // namespace hes
