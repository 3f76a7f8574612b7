#include <blobtree/fields/roots.h>
#include <blobtree/polygonize/mesh_bvh.h>
#include <blobtree/polygonize/verify.h>
#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/raymarch/csg_scene.h>
#include <blobtree/raymarch/slab.h>
#include <blobtree/tree/tree.h>

#include "parallel_util.h"

#include <algorithm>
#include <cmath>
#include <memory>

namespace blobtree {

namespace {

/// The root of g(s) = f(o + s d) - iso in the bracket [a, b], where ga = g(a) and gb = g(b)
/// have opposite signs (or one is 0), by refineRoot to @p tolerance in s.
Real refineOnLine(Evaluator& e, const Vec3& o, const Vec3& d, Real a, Real ga, Real b, Real gb,
                  Real iso, Real tolerance) {
    auto g = [&](Real s, Real& v, Real& dv) {
        Vec3 grad;
        v = e.valueAndGradient(o + s * d, grad) - iso;
        dv = grad.dot(d);
    };
    return refineRoot(a, b, ga, gb, g, tolerance);
}

/// SplitMix64 (Steele, Lea & Flood 2014): a reproducible stream per ray.
struct SplitMix {
    std::uint64_t state;
    std::uint64_t next() {
        std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    Real uniform() { return Real(next() >> 11) * (Real(1) / Real(std::uint64_t(1) << 53)); }
};

Vec3 uniformSphere(SplitMix& rng) {
    Real z = 1 - 2 * rng.uniform();
    Real r = std::sqrt(std::max(Real(0), 1 - z * z));
    Real phi = 2 * kPi * rng.uniform();
    return Vec3(r * std::cos(phi), r * std::sin(phi), z);
}

Real angleBetween(const Vec3& a, const Vec3& b) {
    return std::atan2(a.cross(b).norm(), a.dot(b));
}

struct DistanceAccumulator {
    std::size_t count = 0, failed = 0;
    Real max = 0;
    long double sum = 0, sum2 = 0;
    void add(Real d) {
        if (!std::isfinite(d)) {
            ++failed;
            return;
        }
        ++count;
        max = std::max(max, d);
        sum += d;
        sum2 += static_cast<long double>(d) * d;
    }
    void merge(const DistanceAccumulator& o) {
        count += o.count;
        failed += o.failed;
        max = std::max(max, o.max);
        sum += o.sum;
        sum2 += o.sum2;
    }
    DistanceStats stats() const {
        DistanceStats s;
        s.count = count;
        s.failed = failed;
        s.max = max;
        s.mean = count ? Real(sum / count) : 0;
        s.rms = count ? Real(std::sqrt(sum2 / count)) : 0;
        return s;
    }
};

}  // namespace

// ---------------------------------------------------------------------------------------------

FieldRayCaster::FieldRayCaster(const Program& program, Real minFeature, Real tolerance)
    : m_eval(program),
      m_minLength(minFeature * program.scale()),
      m_tolerance(tolerance * program.scale()),
      m_iso(program.params().iso) {
    const AABB& b = program.bounds();
    m_clip = b.isFinite() ? b.inflated(1e-9 * program.scale()) : AABB::entire();
}

Real FieldRayCaster::field(const Ray& ray, Real t) { return m_eval.value(ray.at(t)) - m_iso; }

bool FieldRayCaster::firstHit(const Ray& ray, Real tMin, Real tMax, Real& tHit) {
    Real dl = ray.d.norm();
    if (!(dl > 0) || !std::isfinite(dl)) return false;
    Real t0 = tMin, t1 = tMax;
    if (!m_clip.isFinite() || !intersectAABB(ray, m_clip, tMin, tMax, t0, t1)) return false;
    if (!std::isfinite(t0) || !std::isfinite(t1)) return false;
    const Real minLen = m_minLength / dl, tol = m_tolerance / dl;

    // Front to back: the stack holds the far halves below the near ones
    struct Segment {
        Real a, b;
    };
    Segment stack[128];
    int top = 0;
    stack[top++] = {t0, t1};
    while (top > 0) {
        Segment s = stack[--top];
        AABB box;
        box.extend(ray.at(s.a));
        box.extend(ray.at(s.b));
        Interval f = m_eval.bound(box);
        ++m_bounds;
        if (f.hi <= m_iso || f.lo > m_iso) continue;  // no crossing in this segment
        if (s.b - s.a <= minLen || top >= 126) {
            Real ga = field(ray, s.a), gb = field(ray, s.b);
            if ((ga > 0) == (gb > 0)) continue;
            Real t = refineOnLine(m_eval, ray.o, ray.d, s.a, ga, s.b, gb, m_iso, tol);
            if (t > tMin && t < tMax) {
                tHit = t;
                return true;
            }
            continue;
        }
        Real mid = 0.5 * (s.a + s.b);
        stack[top++] = {mid, s.b};
        stack[top++] = {s.a, mid};
    }
    return false;
}

Real projectToSurface(Evaluator& eval, const Vec3& p, Real maxDistance, Vec3* onSurface,
                      Real tolerance) {
    const Real iso = eval.program().params().iso;
    if (!(tolerance > 0)) tolerance = 1e-14 * std::max(eval.program().scale(), p.lpNorm<Eigen::Infinity>());
    Vec3 grad;
    Real g0 = eval.valueAndGradient(p, grad) - iso;
    if (g0 == 0) {
        if (onSurface) *onSurface = p;
        return 0;
    }
    Real gn = grad.norm();
    if (!(gn > 0) || !std::isfinite(gn) || !std::isfinite(g0)) return kInfinity;
    const bool in0 = g0 > 0;
    Real best = kInfinity;
    Vec3 bestPoint = p;

    // 1. Along the gradient line: a sign change bracketed from the Newton estimate outwards,
    //    towards the surface first, then the other way
    Vec3 u = grad / gn;
    const Real s0 = -g0 / gn;
    for (Real sign : {Real(1), Real(-1)}) {
        Real sPrev = 0, gPrev = g0, s = sign * s0, g = 0;
        bool found = false;
        for (int k = 0; k < 64 && std::fabs(s) <= std::min(maxDistance, best); ++k) {
            g = eval.value(p + s * u) - iso;
            if ((g > 0) != in0) {
                found = true;
                break;
            }
            sPrev = s;
            gPrev = g;
            s *= 2;
        }
        if (!found) continue;
        Real sr = refineOnLine(eval, p, u, sPrev, gPrev, s, g, iso, tolerance);
        if (std::fabs(sr) < best) {
            best = std::fabs(sr);
            bestPoint = p + sr * u;
        }
    }

    // 2. Along the gradient field: Newton projection steps x - g grad / |grad|^2 (each at most
    //    maxDistance / 8 long) until the sign changes, then the last step is refined. Near a
    //    saddle the straight line may miss a nearby surface that this path finds.
    Vec3 x = p, gx = grad;
    Real g = g0;
    for (int it = 0; it < 64; ++it) {
        Real n2 = gx.squaredNorm();
        if (!(n2 > 0) || !std::isfinite(n2)) break;
        Vec3 step = -(g / n2) * gx;
        Real len = step.norm();
        const Real maxStep = maxDistance / 8;
        if (len > maxStep) step *= maxStep / len;
        Vec3 y = x + step;
        if ((y - p).norm() > std::min(maxDistance, best)) break;
        Vec3 gy;
        Real fy = eval.valueAndGradient(y, gy) - iso;
        if ((fy > 0) != in0 || fy == 0) {
            Real l = step.norm();
            Vec3 d = step / l;
            Real sr = refineOnLine(eval, x, d, 0, g, l, fy, iso, tolerance);
            Vec3 q = x + sr * d;
            if ((q - p).norm() < best) {
                best = (q - p).norm();
                bestPoint = q;
            }
            break;
        }
        x = y;
        g = fy;
        gx = gy;
    }
    if (onSurface && std::isfinite(best)) *onSurface = bestPoint;
    return best;
}

// ---------------------------------------------------------------------------------------------

VerifyReport verifyMesh(const Program& program, const IndexedMesh& mesh,
                        const VerifyOptions& options, const ProgressCallback& progress) {
    if (!program.valid()) throw InvalidArgument("program", "empty program");
    detail::Stopwatch clock;
    VerifyReport rep;
    rep.topology = analyzeMesh(mesh);
    rep.scale = program.scale();
    const Real maxDist = options.maxProjection * program.scale();
    const std::size_t nPoints = mesh.points.size();
    auto validTri = [&](const MeshTriangle& t) {
        return t[0] < nPoints && t[1] < nPoints && t[2] < nPoints;
    };

    detail::runWithThreads(options.threads, [&] {
        detail::ThreadLocal<Evaluator> evaluators([&] { return Evaluator(program); });

        // Distances of vertices and centroids, normals, orientation
        const std::vector<Vec3> meshNormals =
            mesh.hasNormals() ? mesh.normals : faceAreaNormals(mesh);
        rep.meshHasNormals = mesh.hasNormals();
        struct Local {
            DistanceAccumulator vertex, centroid;
            std::size_t normals = 0, flipped = 0;
            Real maxAngle = 0;
            long double sumAngle = 0;
        };
        detail::ThreadLocal<Local> locals;
        const std::size_t nTris = options.centroids ? mesh.triangles.size() : 0;
        const std::size_t nOrient = mesh.triangles.size();
        {
            detail::StageProgress stage(progress, "project", nPoints + nOrient);
            detail::parallelFor(std::size_t(0), nPoints, [&](std::size_t v) {
                if (stage.cancelled()) return;
                Evaluator& e = evaluators.local();
                Local& l = locals.local();
                const Vec3& p = mesh.points[v];
                l.vertex.add(projectToSurface(e, p, maxDist));
                Vec3 grad;
                e.valueAndGradient(p, grad);
                Real gn = grad.norm();
                const Vec3& mn = meshNormals[v];
                if (gn > 0 && std::isfinite(gn) && mn.squaredNorm() > 0) {
                    Real a = angleBetween(mn, Vec3(-grad / gn));
                    ++l.normals;
                    l.maxAngle = std::max(l.maxAngle, a);
                    l.sumAngle += a;
                }
                stage.add(1);
            });
            detail::parallelFor(std::size_t(0), nOrient, [&](std::size_t f) {
                if (stage.cancelled()) return;
                const MeshTriangle& t = mesh.triangles[f];
                if (!validTri(t)) return;
                Evaluator& e = evaluators.local();
                Local& l = locals.local();
                const Vec3 &a = mesh.points[t[0]], &b = mesh.points[t[1]], &c = mesh.points[t[2]];
                Vec3 centroid = (a + b + c) / 3;
                if (f < nTris) l.centroid.add(projectToSurface(e, centroid, maxDist));
                Vec3 grad;
                e.valueAndGradient(centroid, grad);
                if ((b - a).cross(c - a).dot(grad) > 0) ++l.flipped;
                stage.add(1);
            });
            stage.finish();
        }
        DistanceAccumulator vAcc, cAcc;
        long double sumAngle = 0;
        for (const Local& l : locals) {
            vAcc.merge(l.vertex);
            cAcc.merge(l.centroid);
            rep.normalsCompared += l.normals;
            rep.flippedTriangles += l.flipped;
            rep.maxNormalAngle = std::max(rep.maxNormalAngle, l.maxAngle);
            sumAngle += l.sumAngle;
        }
        rep.vertexDistance = vAcc.stats();
        rep.centroidDistance = cAcc.stats();
        rep.meanNormalAngle = rep.normalsCompared ? Real(sumAngle / rep.normalsCompared) : 0;

        // Rays against the mesh and against the field
        if (options.rays == 0) return;
        TriangleBvh bvh(mesh);
        AABB target = program.bounds();
        if (!target.isFinite()) target = AABB();
        target.extend(bvh.bounds());
        if (target.empty()) return;
        const Vec3 centre = target.center();
        const Real radius = std::max(Real(0.5) * target.diagonal(), Real(1e-12) * program.scale());
        const bool clipToTarget = !program.bounds().isFinite();
        const AABB clip = target.inflated(1e-3 * program.scale());
        detail::ThreadLocal<FieldRayCaster> casters([&] {
            FieldRayCaster c(program, options.rayMinFeature);
            if (clipToTarget) c.setClip(clip);
            return c;
        });
        IntersectOptions io;
        io.minFeature = options.rayMinFeature;
        // One CSG plan (if the tree has one) for all threads
        const std::shared_ptr<const CsgScene> csg = CsgScene::build(program);
        detail::ThreadLocal<std::unique_ptr<BlobIntersector>> intersectors(
            [&] { return std::make_unique<BlobIntersector>(program, io, csg); });
        // The field's first hit (an unbounded solid is traced within the clip box only)
        auto fieldHit = [&](const Ray& ray, Real& t) {
            if (options.fieldRays == FieldRayMethod::IntervalBisection)
                return casters.local().firstHit(ray, 0, kInfinity, t);
            Real t0 = 0, t1 = kInfinity;
            if (clipToTarget && !intersectAABB(ray, clip, 0, kInfinity, t0, t1)) return false;
            BlobHit bh;
            if (!intersectors.local()->closestHit(ray, std::max(Real(0), std::nextafter(t0, -kInfinity)), t1, bh))
                return false;
            t = bh.t;
            return true;
        };
        struct RayLocal {
            std::size_t agree = 0, both = 0, meshOnly = 0, fieldOnly = 0;
            Real maxDist = 0;
            long double sumDist = 0;
        };
        detail::ThreadLocal<RayLocal> rayLocals;
        detail::StageProgress stage(progress, "rays", options.rays);
        detail::parallelFor(std::size_t(0), options.rays, [&](std::size_t r) {
            if (stage.cancelled()) return;
            SplitMix rng{options.seed * 0x100000001B3ull + r};
            Vec3 o = centre + 2 * radius * uniformSphere(rng);
            Vec3 q(target.lo.x() + rng.uniform() * (target.hi.x() - target.lo.x()),
                   target.lo.y() + rng.uniform() * (target.hi.y() - target.lo.y()),
                   target.lo.z() + rng.uniform() * (target.hi.z() - target.lo.z()));
            Ray ray(o, q - o);
            MeshHit mh;
            bool hitMesh = bvh.closestHit(ray, 0, kInfinity, mh);
            Real tf = 0;
            bool hitField = fieldHit(ray, tf);
            RayLocal& l = rayLocals.local();
            if (hitMesh == hitField) ++l.agree;
            if (hitMesh && hitField) {
                ++l.both;
                Real d = (ray.at(mh.t) - ray.at(tf)).norm();
                l.maxDist = std::max(l.maxDist, d);
                l.sumDist += d;
            } else if (hitMesh) {
                ++l.meshOnly;
            } else if (hitField) {
                ++l.fieldOnly;
            }
            stage.add(1);
        });
        stage.finish();
        long double sumDist = 0;
        for (const RayLocal& l : rayLocals) {
            rep.raysAgree += l.agree;
            rep.raysBothHit += l.both;
            rep.raysMeshOnly += l.meshOnly;
            rep.raysFieldOnly += l.fieldOnly;
            rep.maxHitDistance = std::max(rep.maxHitDistance, l.maxDist);
            sumDist += l.sumDist;
        }
        rep.rays = options.rays;
        rep.rayAgreement = Real(rep.raysAgree) / Real(rep.rays);
        rep.meanHitDistance = rep.raysBothHit ? Real(sumDist / rep.raysBothHit) : 0;
    });
    rep.seconds = clock.seconds();
    return rep;
}

}  // namespace blobtree
