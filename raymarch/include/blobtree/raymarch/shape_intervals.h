#pragma once
/// @file shape_intervals.h
/// Exact ray tests for every ImplicitShape type (implicit.h), dispatched on the type: the
/// first hit, and the intervals of the ray inside the solid {F < 0} for CSG. Only the
/// shape's parameters are read; its F is not called. And F with its gradient at a hit point.

#include <blobtree/fields/implicit.h>
#include <blobtree/raymarch/ray.h>
#include <blobtree/raymarch/ray_intervals.h>

namespace blobtree {

/// First hit with tMin < t < tMax.
bool intersectShape(const Ray& ray, const ImplicitShape& shape, Real tMin, Real tMax,
                    ShapeHit& hit);

/// Appends to @p out the closed intervals of [tMin, tMax] where the ray is inside the shape
/// (F < 0), from its sorted crossings and the sign of F between them. Zero-length intervals
/// (tangent double roots) are dropped; intervals that touch are merged.
void shapeIntervals(const Ray& ray, const ImplicitShape& shape, Real tMin, Real tMax,
                    RayIntervals& out);

/// Which ends of a shape's intervals a first-hit query takes: an interval's start t0 where
/// entryLo < t0 < entryHi, its end t1 where exitLo < t1 < exitHi; ends come in ascending
/// order, and a start past entryLo that is not before entryHi ends the search.
struct EndWindows {
    Real entryLo, entryHi, exitLo, exitHi;
};

/// The first end of shapeIntervals(ray, shape, tMin, tMax, ...) that @p windows accepts, where
/// the shape has a search that skips work the intervals need (the convex superellipsoid: the
/// exit is not refined when the entry is taken). @return 1 with @p t and @p entering (the end
/// starts an interval), 0 if no end is accepted, -1 where there is no such search:
/// shapeIntervals answers then.
int shapeFirstEnd(const Ray& ray, const ImplicitShape& shape, Real tMin, Real tMax,
                  const EndWindows& windows, Real& t, bool& entering);
/// False where shapeFirstEnd always returns -1 for @p shape (so that callers skip it).
bool shapeHasFirstEnd(const ImplicitShape& shape);

/// F and grad F at @p p (for the normal at a hit): ImplicitShape::valueAndGradient, or the
/// same function by a cheaper evaluation where one exists (the superellipsoid's).
Real shapeValueAndGradient(const ImplicitShape& shape, const Vec3& p, Vec3& gradient);

}  // namespace blobtree
