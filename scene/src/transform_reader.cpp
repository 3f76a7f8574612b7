#include "transform_reader.h"

namespace blobtree::detail {

namespace {

/// "scale": one number (uniform) or three.
Affine readScale(const JsonInput& in, const json& s, const Where& w) {
    Vec3 factors;
    if (s.is_number()) {
        factors = Vec3::Constant(in.real(s, w));
    } else if (s.is_array()) {
        factors = in.vec3(s, w);
    } else {
        in.fail(w, "must be a number or an array of 3 numbers, got " + describeValue(s));
    }
    return Affine::scaling(factors);
}

/// "rotate": {"axis": [x, y, z], "degrees": d}.
Affine readRotation(const JsonInput& in, const json& r, const Where& w) {
    in.object(r, w, "an object {\"axis\": [x, y, z], \"degrees\": d}");
    in.checkKeys(r, w, {"axis", "degrees"}, "\"rotate\"", false);
    Vec3 axis = in.requireVec3(r, w, "axis");
    Real degrees = in.requireReal(r, w, "degrees");
    if (!(axis.norm() > 0)) in.fail(w.key("axis"), "must not be the zero vector");
    return Affine::rotation(axis, degrees);
}

/// A 4x4 row-major affine matrix: 4 rows of 4 numbers (or 16 numbers), last row 0 0 0 1.
Affine readMatrix(const JsonInput& in, const json& v, const Where& w) {
    in.array(v, w, "a 4x4 matrix (4 rows of 4 numbers)");
    std::array<std::array<Real, 4>, 4> rows{};
    if (v.size() == 16) {
        for (std::size_t i = 0; i < 16; ++i) {
            rows[i / 4][i % 4] = in.real(v[i], w.at(static_cast<std::int64_t>(i)));
        }
    } else if (v.size() == 4) {
        for (std::size_t i = 0; i < 4; ++i) {
            rows[i] = in.numbers<4>(v[i], w.at(static_cast<std::int64_t>(i)));
        }
    } else {
        in.fail(w, "must be a 4x4 matrix (4 rows of 4 numbers), got an array of " +
                       std::to_string(v.size()));
    }
    if (rows[3][0] != 0 || rows[3][1] != 0 || rows[3][2] != 0 || rows[3][3] != 1) {
        in.fail(v.size() == 4 ? w.at(3) : w, "the last row must be [0, 0, 0, 1] (an affine map)");
    }
    Affine a;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j)
            a.A(i, j) = rows[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
        a.b[i] = rows[static_cast<std::size_t>(i)][3];
    }
    return a;
}

}  // namespace

Affine readTransform(const JsonInput& in, const json& obj, const Where& w) {
    Affine m = Affine::identity();
    bool any = false;
    auto compose = [&](const Affine& part, const char* field) {
        try {
            validateAffine(part, field);
        } catch (const InvalidArgument& e) {
            in.failBuilder(w, e);
        }
        m = any ? part * m : part;
        any = true;
    };
    if (const json* s = JsonInput::find(obj, "scale")) {
        compose(readScale(in, *s, w.key("scale")), "scale");
    }
    if (const json* r = JsonInput::find(obj, "rotate")) {
        compose(readRotation(in, *r, w.key("rotate")), "rotate");
    }
    if (const json* t = JsonInput::find(obj, "translate")) {
        compose(Affine::translation(in.vec3(*t, w.key("translate"))), "translate");
    }
    if (const json* mj = JsonInput::find(obj, "matrix")) {
        compose(readMatrix(in, *mj, w.key("matrix")), "matrix");
    }
    return m;
}

}  // namespace blobtree::detail
