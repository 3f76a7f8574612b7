// The Evaluator: per-thread scratch and the public entry points of each evaluation mode
// (eval_point.cpp, eval_batch.cpp, eval_interval.cpp, specialize.cpp).

#include "eval_common.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace blobtree {

Evaluator::Evaluator(const Program& program)
    : m_program(program), m_scratch(std::make_unique<detail::EvalScratch>()) {
    if (!program.valid()) throw std::invalid_argument("Evaluator: empty program");
}
Evaluator::~Evaluator() = default;

void Evaluator::setProgram(const Program& program) {
    if (!program.valid()) throw std::invalid_argument("Evaluator: empty program");
    m_program = program;
}
Evaluator::Evaluator(Evaluator&&) noexcept = default;
Evaluator& Evaluator::operator=(Evaluator&&) noexcept = default;

Real Evaluator::value(const Vec3& p) {
    ++m_evaluations;
    return detail::evalTape(m_program.data(), 0, p, nullptr, *m_scratch, 0);
}

Real Evaluator::valueAndGradient(const Vec3& p, Vec3& gradient) {
    ++m_evaluations;
    return detail::evalTape(m_program.data(), 0, p, &gradient, *m_scratch, 0);
}

Vec3 Evaluator::centralGradient(const Vec3& p, Real* value) {
    // h = cbrt(eps) * scale balances rounding (eps |f| / h) against truncation (h^2 f''' / 6).
    const Real h = std::cbrt(std::numeric_limits<Real>::epsilon()) * m_program.scale();
    // The six points (and p), evaluated together (one BVH walk per primitive group for all)
    Vec3 pts[7];
    for (int i = 0; i < 3; ++i) {
        pts[2 * i] = p;
        pts[2 * i + 1] = p;
        pts[2 * i][i] += h;  // the step actually taken is (a_i - b_i), representable by construction
        pts[2 * i + 1][i] -= h;
    }
    pts[6] = p;
    const std::size_t n = value ? 7 : 6;
    Real f[7];
    detail::gatherLeaves(m_program.data(), pts, n, *m_scratch);
    m_scratch->leaves.active = true;
    for (std::size_t i = 0; i < n; ++i) f[i] = this->value(pts[i]);
    m_scratch->leaves.active = false;
    if (value) *value = f[6];
    Vec3 g;
    for (int i = 0; i < 3; ++i) g[i] = (f[2 * i] - f[2 * i + 1]) / (pts[2 * i][i] - pts[2 * i + 1][i]);
    return g;
}

void Evaluator::values(const Vec3* points, std::size_t n, Real* out) {
    m_evaluations += n;
    detail::batchTape(m_program.data(), points, n, out, *m_scratch);
}

void Evaluator::valuesAndGradients(const Vec3* points, std::size_t n, Real* out, Vec3* grads) {
    m_evaluations += n;
    detail::batchTapeGradients(m_program.data(), points, n, out, grads, *m_scratch);
}

void Evaluator::valuesInBox(const AABB& box, const Vec3* points, std::size_t n, Real* out) {
    m_evaluations += n;
    Program sp = specialize(m_program, box);
    detail::batchTape(sp.data(), points, n, out, *m_scratch);
}

void Evaluator::latticeValues(const Vec3& origin, Real h, const std::int32_t base[3], int n,
                              Real* out) {
    if (n <= 0) return;
    m_evaluations += std::size_t(n) * std::size_t(n) * std::size_t(n);
    detail::latticeTape(m_program.data(), origin, h, base, n, out, *m_scratch);
}

Interval Evaluator::bound(const AABB& box) {
    return detail::boundTape(m_program.data(), 0, box, *m_scratch, 0);
}

Real Evaluator::lipschitz(const AABB& box) {
    return detail::lipTape(m_program.data(), 0, box, *m_scratch, 0);
}

}  // namespace blobtree
