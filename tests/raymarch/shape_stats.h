#pragma once
/// @file shape_stats.h
/// Bookkeeping of the random-ray shape tests: hit/miss agreement with the reference outside
/// the grazing margin, and errors in units of u (|o| + scale) (distance) or
/// u (|o| + scale) / |cos theta| (t error, theta the angle between ray and normal).

#include <catch2/catch.hpp>
#include <cstdio>
#include <sstream>
#include <string>

namespace blobtree::test {

struct ShapeStats {
    const char* name = "";
    int rays = 0, refHits = 0, grazing = 0, missed = 0, falseHits = 0, nonFinite = 0;
    double maxTError = 0;      ///< max |t - tRef| |d| |cos| / (u (|o| + scale))
    double maxDistError = 0;   ///< max dist(p, surface) / (u (|o| + scale))
    std::string firstFailure;  ///< description of the first failing ray

    void fail(const std::string& what) {
        if (firstFailure.empty()) firstFailure = what;
    }
    void print() const {
        std::printf(
            "[raymarch] %-28s rays %7d  ref hits %7d  grazing %5d  missed %d  false %d  "
            "non-finite %d  max t err %.3g  max dist err %.3g\n",
            name, rays, refHits, grazing, missed, falseHits, nonFinite, maxTError, maxDistError);
    }
};

/// Grazing margin of the tests: 2^8 u (|o| + scale) (reliability.md section 4).
inline double grazingMargin(double originNorm, double scale) {
    return 256 * kMachineEpsilon * (originNorm + scale);
}

/// Prints @p st and checks the random-ray criteria: no missed, false or non-finite hits,
/// t and distance errors within 2^8 of their units, and more than @p minRefHits reference hits.
inline void checkShapeStats(const ShapeStats& st, int minRefHits) {
    st.print();
    INFO(st.name << ": " << st.firstFailure);
    CHECK(st.missed == 0);
    CHECK(st.falseHits == 0);
    CHECK(st.nonFinite == 0);
    CHECK(st.maxTError <= 256);
    CHECK(st.maxDistError <= 256);
    CHECK(st.refHits > minRefHits);
}

}  // namespace blobtree::test
