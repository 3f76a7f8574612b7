#include <blobtree/fields/aabb.h>
#include <blobtree/fields/math.h>

#include <Eigen/SVD>

namespace blobtree {

Real spectralNorm(const Mat3& A) {
    Eigen::JacobiSVD<Mat3> svd(A);
    // Round up by a few ulps: the SVD is accurate to a small multiple of u.
    return svd.singularValues()(0) * (1 + gamma(16));
}

AABB AABB::transformed(const Affine& m) const {
    if (empty()) return AABB();
    if (!isFinite()) {
        // An unbounded box stays unbounded except along axes the map does not mix.
        return AABB::entire();
    }
    // Center-extent form: |A| h bounds the half extent (Arvo 1990), rounded outward.
    Vec3 c = m.apply(center());
    Vec3 h = 0.5 * extent();
    Vec3 e = m.A.cwiseAbs() * h;
    // Rounding of the products and sums, for the centre and for any transformed point of
    // the box: bounded by gamma(6) (|A| (|centre| + h) + |b|).
    Vec3 slack = (m.A.cwiseAbs() * (center().cwiseAbs() + h) + m.b.cwiseAbs()) * gamma(6);
    return AABB(c - e - slack, c + e + slack);
}

}  // namespace blobtree
