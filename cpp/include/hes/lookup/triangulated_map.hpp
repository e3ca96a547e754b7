// Scattered-data interpolation as VECTO does it for fuel and transmission loss maps
// (vecto-model-notes §4.3, §4.8): a Delaunay triangulation of the raw (x, y) points, built by
// Bowyer–Watson in the given point order, then linear interpolation on the triangle that holds
// the query point. There is no extrapolation: outside the convex hull a tolerant containment test
// (barycentric coordinates down to -1e-6) is tried, and if that fails the result is NaN.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hes {

class TriangulatedMap {
public:
    TriangulatedMap() = default;
    // Points are inserted in the given order (it decides the diagonal of cocircular point sets,
    // as in VECTO). Throws InputError(field, ...) for columns of different length, fewer than 3
    // points, non-finite values, duplicate (x, y) points (naming the point index) or all points
    // collinear.
    TriangulatedMap(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& z,
                    const std::string& field);

    // Barycentric interpolation in the containing triangle; NaN when (x, y) is outside the hull
    // even with the 1e-6 tolerance. `cursor` is caller-owned state (the last triangle found), so
    // consecutive nearby queries are fast; the map itself is immutable and thread-safe.
    double operator()(double x, double y, std::size_t& cursor) const;
    double operator()(double x, double y) const {
        std::size_t c = 0;
        return (*this)(x, y, c);
    }
    // The same lookup by the plain walk from the cursor alone, without the bucket index: the
    // reference the indexed lookup must equal bit for bit, value and cursor (tests).
    double walk_lookup(double x, double y, std::size_t& cursor) const;
    // True when operator() gives a value at (x, y).
    bool contains(double x, double y) const;
    std::size_t triangle_count() const { return cells_.size(); }
    bool empty() const { return cells_.empty(); }

private:
    // One triangle with what a lookup needs: barycentric coordinates of (x, y) relative to vertex 0
    // are l1 = b11*dx + b12*dy, l2 = b21*dx + b22*dy, l0 = 1 - l1 - l2 (dx = x - x0, dy = y - y0),
    // and the value is z0 + l1*dz1 + l2*dz2. neighbour[i] is across the edge opposite vertex i
    // (-1 on the hull).
    struct Cell {
        double x0, y0, z0;
        double b11, b12, b21, b22;
        double dz1, dz2;
        // A point whose smallest computed coordinate here is at least `robust` lies farther inside
        // this triangle than rounding lets any other triangle accept it, so every walk ends here
        // (+inf for slivers: never taken on that ground).
        double robust;
        std::int32_t neighbour[3];
        std::int32_t sliver;  // index in slivers_, or -1
    };
    // A triangle so thin (typically on a hull edge through nearly collinear points) that the
    // transform above would lose the coordinates to cancellation; they are then evaluated from
    // the vertices in double-double precision.
    struct Sliver {
        double x[3], y[3], z[3];
        double twice_area;
    };
    struct Weights {
        double l[3];
        int lowest;  // index of the smallest
    };
    Weights weights(const Cell& c, double x, double y) const;
    // Index of the triangle holding (x, y) (tolerantly when needed), or -1; updates cursor. The
    // walk from the cursor (walk) decides; locate takes a short cut through the bucket index only
    // where the walk provably ends in the same triangle.
    // Both give the weights of (x, y) in the triangle found in `out`.
    std::ptrdiff_t locate(double x, double y, std::size_t& cursor, Weights& out) const;
    std::ptrdiff_t walk(double x, double y, std::size_t& cursor, Weights& out) const;
    double value(std::ptrdiff_t t, const Weights& b) const;
    void build_buckets(double x_lo, double x_hi, double y_lo, double y_hi);

    std::vector<Cell> cells_;
    std::vector<Sliver> slivers_;
    // How far beyond the hull the 1e-6 tolerance of any triangle reaches: a point farther out
    // than this gets NaN without scanning all triangles.
    double tolerance_reach_ = 0;
    // Bucket index, built once: a uniform grid over the points' bounding box, each bucket naming
    // the triangle that holds its centre (or the hull triangle nearest it), where a short walk
    // for a point in that bucket starts.
    double grid_x0_ = 0, grid_y0_ = 0, grid_sx_ = 0, grid_sy_ = 0;  // origin, buckets per unit
    double grid_x1_ = 0, grid_y1_ = 0, far_margin_ = 0;               // far corner; beyond it by the margin: no value
    std::int32_t grid_nx_ = 0, grid_ny_ = 0;
    std::vector<std::int32_t> bucket_start_;
};

}  // namespace hes
