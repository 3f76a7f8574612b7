#pragma once
/// @file instancing.h
/// Instancing: intersect a shape placed by an affine map worldFromLocal by transforming the
/// ray into the shape's space. The direction is transformed by the linear part and NOT
/// normalised, so t is the same in both spaces. Points go back by worldFromLocal, normals by
/// the inverse transpose of its linear part (then normalised).

#include <blobtree/raymarch/ray.h>

namespace blobtree {

/// An affine placement with its inverse and normal matrix, computed once.
class Instance {
  public:
    Instance() = default;
    explicit Instance(const Affine& worldFromLocal)
        : worldFromLocal_(worldFromLocal),
          localFromWorld_(worldFromLocal.inverse()),
          normalToWorld_(localFromWorld_.A.transpose()) {}

    const Affine& worldFromLocal() const { return worldFromLocal_; }
    const Affine& localFromWorld() const { return localFromWorld_; }

    /// The ray in local space (same t).
    Ray rayToLocal(const Ray& world) const {
        return Ray(localFromWorld_.apply(world.o), localFromWorld_.applyLinear(world.d));
    }
    Vec3 pointToWorld(const Vec3& local) const { return worldFromLocal_.apply(local); }
    /// A local normal (any length) to a unit world normal: (A^-1)^T n / |(A^-1)^T n|.
    Vec3 normalToWorld(const Vec3& localNormal) const {
        Vec3 n = normalToWorld_ * localNormal;
        Real len = n.norm();
        return len > 0 ? Vec3(n / len) : Vec3::Zero();
    }
    /// A local hit to world space; pError is mapped by |A| (plus the rounding of the map).
    ShapeHit hitToWorld(const ShapeHit& local) const {
        ShapeHit w;
        w.t = local.t;
        w.p = pointToWorld(local.p);
        Mat3 absA = worldFromLocal_.A.cwiseAbs();
        w.pError = absA * local.pError +
                   gamma(3) * (absA * local.p.cwiseAbs() + worldFromLocal_.b.cwiseAbs());
        return w;
    }

  private:
    Affine worldFromLocal_;
    Affine localFromWorld_;
    Mat3 normalToWorld_ = Mat3::Identity();
};

}  // namespace blobtree
