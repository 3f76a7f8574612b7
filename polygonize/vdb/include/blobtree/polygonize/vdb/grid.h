#pragma once
/// @file grid.h
/// Conversions between SampledGrid and openvdb::FloatGrid (see vdb.h for the layout and the
/// metadata). Includes OpenVDB: use vdb.h where OpenVDB types are not needed.

#include <blobtree/polygonize/sampling.h>

#include <openvdb/openvdb.h>

#include <string>

namespace blobtree {

/// openvdb::initialize(), once (thread-safe).
void initializeOpenVdb();

/// A new FloatGrid holding @p grid.
openvdb::FloatGrid::Ptr toFloatGrid(const SampledGrid& grid, const std::string& name = "field");

/// The SampledGrid of a FloatGrid written by toFloatGrid. Throws IoError (with an empty path)
/// if it lacks the "iso" metadata or its transform is not a uniform linear map.
SampledGrid fromFloatGrid(const openvdb::FloatGrid& grid);

}  // namespace blobtree
