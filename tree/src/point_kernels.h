#pragma once
// Inline forms of the kernels for the innermost loops over point members (sampling lattices,
// SPH densities): withPointKernel(k, f) calls f(K) once, K(u) for u = a^2 in [0, uCut] (the
// callers clamp u to the cut and mask the contribution beyond it), so that the loop over
// members is compiled once per kernel form, without a switch inside it.

#include <blobtree/fields/kernels.h>

#include <cmath>
#include <type_traits>

namespace blobtree::detail {

template <typename F>
void withPointKernel(const Kernel& k, F&& f) {
    if (k.type == KernelType::Wyvill) {
        f([](Real u) { return 1 + u * (Real(-22) / 9 + u * (Real(17) / 9 + u * (Real(-4) / 9))); });
        return;
    }
    if (k.type == KernelType::Poly && k.exponent >= 1 && k.exponent <= 4) {
        auto poly = [&](auto exponent) {
            constexpr int e = decltype(exponent)::value;
            f([](Real u) {
                Real w = 1 - u, r = w;
                for (int j = 1; j < e; ++j) r *= w;
                return r;
            });
        };
        switch (k.exponent) {
            case 1: poly(std::integral_constant<int, 1>()); break;
            case 2: poly(std::integral_constant<int, 2>()); break;
            case 3: poly(std::integral_constant<int, 3>()); break;
            default: poly(std::integral_constant<int, 4>()); break;
        }
        return;
    }
    if (k.type == KernelType::CubicSpline) {
        // Kernel::valueSq's own branch-free form (the same value to the last bit)
        f([](Real u) { return cubicSplinePieces(std::sqrt(u)); });
        return;
    }
    f([&k](Real u) { return k.valueSq(u); });
}

}  // namespace blobtree::detail
