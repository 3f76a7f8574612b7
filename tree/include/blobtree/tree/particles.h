#pragma once
/// @file particles.h
/// A particle set: one BlobTree leaf holding N point centres, with one kernel and optional
/// per-particle support radii and strengths, stored as structure-of-arrays from the input to
/// the compiled program (no Tree node, no object per particle). Its field is the sum of the N
/// point fields s_j K(|p - x_j| / R_j).
///
/// With ParticleWeights::Sph, particle j's strength is multiplied by 1 / rho_j, where
/// rho_j = sum_k K(|x_j - x_k| / R_k) over all particles k (j included): the field's density
/// at x_j with unit strengths. With the cubic_spline kernel this is the SPH level set
/// sum_j (m_j / rho_j) W(x - x_j) that fluid simulators and splashsurf reconstruct (the
/// normalisation of W cancels), whose surface lies at about 0.6.

#include <blobtree/fields/aabb.h>
#include <blobtree/fields/kernels.h>
#include <blobtree/fields/math.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace blobtree {

/// How a particle set's strengths are derived from its input.
enum class ParticleWeights : std::uint8_t {
    None,  ///< the strengths as given
    Sph    ///< each strength divided by the density rho_j at its particle (see above)
};

/// What a particle set is built from. The arrays are shared, never copied by the builder.
struct ParticleInput {
    std::shared_ptr<const std::vector<Vec3>> positions;  ///< N centres
    std::shared_ptr<const std::vector<Real>> radii;      ///< null, or N support radii R_j
    std::shared_ptr<const std::vector<Real>> strengths;  ///< null, or N strengths s_j
    Real radius = 1;    ///< every particle's support radius when radii is null
    Real strength = 1;  ///< every particle's strength when strengths is null
    KernelSpec kernel = KernelSpec::wyvill();
    ParticleWeights weights = ParticleWeights::None;
    /// Where the positions were read from, for writing the scene back ("file" and "format"
    /// keys); empty for particles given inline.
    std::string file, format;
    /// The SPH units the radius came from (0: the radius was given as the support radius):
    /// radius = 2 smoothingLength particleRadius, smoothingLength in units of particleRadius.
    Real particleRadius = 0, smoothingLength = 0;
};

/// A validated particle set: its input and what the builder derived from it.
struct ParticleSet {
    ParticleInput input;
    /// Strengths after the weights; null when there are no weights (then strengthOf reads the
    /// input).
    std::shared_ptr<const std::vector<Real>> weighted;
    AABB centres;         ///< bounds of the centres (empty for an empty set)
    Real maxRadius = 0;   ///< largest R_j
    bool negative = false;  ///< some particle has a negative strength

    std::size_t size() const { return input.positions ? input.positions->size() : 0; }
    const Vec3& position(std::size_t j) const { return (*input.positions)[j]; }
    Real radiusOf(std::size_t j) const { return input.radii ? (*input.radii)[j] : input.radius; }
    /// s_j, weights included.
    Real strengthOf(std::size_t j) const {
        return weighted ? (*weighted)[j]
                        : (input.strengths ? (*input.strengths)[j] : input.strength);
    }
    /// True when every particle has the same strength (no strength array, no weights).
    bool uniformStrength() const { return !weighted && !input.strengths; }
};

}  // namespace blobtree
