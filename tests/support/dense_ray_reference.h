#pragma once
// The first crossing of a ray with {f = iso} by dense sampling of the plain tree, refined by
// bisection: a reference independent of the compiled program and the intersector.

#include <blobtree/raymarch/ray.h>
#include <blobtree/tree/tree.h>

namespace blobtree::testing {

/// First sign change of f - iso on [t0, t1] over @p samples equal steps (@p step is set to
/// their length), bisected to the resolution of doubles; false if no sample pair changes sign.
inline bool referenceFirstHit(const ReferenceEvaluator& ref, Real iso, const Ray& ray, Real t0,
                              Real t1, int samples, Real& tHit, Real& step) {
    step = (t1 - t0) / samples;
    Real a = t0, fa = ref.value(ray.at(a)) - iso;
    for (int i = 1; i <= samples; ++i) {
        Real b = t0 + (t1 - t0) * i / samples, fb = ref.value(ray.at(b)) - iso;
        if ((fa < 0) != (fb < 0)) {
            for (int it = 0; it < 200 && b - a > 0; ++it) {
                Real m = 0.5 * (a + b);
                if (m == a || m == b) break;
                Real fm = ref.value(ray.at(m)) - iso;
                if ((fm < 0) == (fa < 0)) {
                    a = m;
                    fa = fm;
                } else {
                    b = m;
                }
            }
            tHit = 0.5 * (a + b);
            return true;
        }
        a = b;
        fa = fb;
    }
    return false;
}

}  // namespace blobtree::testing
