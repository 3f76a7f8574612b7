#pragma once
/// @file transform_reader.h
/// Internal: reading a transform node's map from "matrix", "translate", "rotate" and "scale".

#include "json_input.h"

namespace blobtree::detail {

/// worldFromChild of the transform node @p obj: matrix * translate * rotate * scale (each
/// optional, the identity if none is given). Refuses singular or non-affine parts.
Affine readTransform(const JsonInput& in, const json& obj, const Where& w);

}  // namespace blobtree::detail
