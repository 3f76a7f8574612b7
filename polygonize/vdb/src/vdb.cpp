// The OpenVDB adapter: every OpenVDB header is included here only (they compile slowly).

#include <blobtree/io/atomic_streambuf.h>
#include <blobtree/polygonize/atomic_file.h>
#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/vdb/grid.h>
#include <blobtree/polygonize/vdb/vdb.h>
#include <blobtree/tree/tree.h>

#include <openvdb/io/Archive.h>
#include <openvdb/io/File.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <ostream>

namespace blobtree {

namespace {

constexpr const char* kCreator = "blobtree";

template <typename MetaT, typename T>
bool readMeta(const openvdb::GridBase& g, const char* name, T& out) {
    auto m = g.getMetadata<MetaT>(name);
    if (!m) return false;
    out = T(m->value());
    return true;
}

/// OpenVDB's archive writer as io::File uses it (a seekable stream: the file records each
/// grid's offset, for delayed loading), on any std::ostream. io::File::write opens the file by
/// name and does not check the stream after writing, so a failed write (a full disk, the file
/// size limit) would go unnoticed.
class ArchiveWriter : public openvdb::io::Archive {
  public:
    void writeSeekable(std::ostream& os, const openvdb::GridCPtrVec& grids) const {
        Archive::write(os, grids, /*seekable=*/true);
    }
};

}  // namespace

void initializeOpenVdb() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

namespace {
/// A sample as OpenVDB takes it: its tools (volumeToMesh among them) refuse non-finite values,
/// so the field's infinite values (an inverse-square kernel on or inside its skeleton) become
/// the largest float of their sign.
float vdbValue(float v) {
    return std::isinf(v) ? std::copysign(std::numeric_limits<float>::max(), v) : v;
}
}  // namespace

openvdb::FloatGrid::Ptr toFloatGrid(const SampledGrid& grid, const std::string& name) {
    initializeOpenVdb();
    using openvdb::Coord;
    openvdb::FloatGrid::Ptr g = openvdb::FloatGrid::create(grid.outsideValue);
    g->setName(name);
    g->setGridClass(openvdb::GRID_UNKNOWN);
    openvdb::math::Transform::Ptr xf =
        openvdb::math::Transform::createLinearTransform(grid.transform.voxelSize);
    xf->postTranslate(openvdb::Vec3d(grid.transform.origin.x(), grid.transform.origin.y(),
                                     grid.transform.origin.z()));
    g->setTransform(xf);

    openvdb::FloatTree& tree = g->tree();
    // Interior boxes as inactive tiles (as large as the box alignment allows)
    for (const BlockBox& b : grid.interior) {
        Coord lo(kBlockDim * b.lo.x(), kBlockDim * b.lo.y(), kBlockDim * b.lo.z());
        Coord hi(kBlockDim * (b.hi.x() + 1) - 1, kBlockDim * (b.hi.y() + 1) - 1,
                 kBlockDim * (b.hi.z() + 1) - 1);
        tree.sparseFill(openvdb::CoordBBox(lo, hi), grid.insideValue, /*active=*/false);
    }
    // One leaf per block; our block layout is the leaf's (z fastest)
    for (const SampledGrid::Block& b : grid.blocks) {
        Coord origin(kBlockDim * b.coord.x(), kBlockDim * b.coord.y(), kBlockDim * b.coord.z());
        auto* leaf = new openvdb::FloatTree::LeafNodeType(origin, grid.outsideValue, false);
        for (openvdb::Index i = 0; i < openvdb::Index(kBlockVoxels); ++i) {
            leaf->setValueOnly(i, vdbValue(b.values[i]));
            leaf->setActiveState(i, b.isActive(int(i)));
        }
        tree.addLeaf(leaf);
    }

    g->insertMeta("iso", openvdb::DoubleMetadata(grid.iso));
    g->insertMeta("voxel_size", openvdb::DoubleMetadata(grid.transform.voxelSize));
    g->insertMeta("band_width_voxels", openvdb::DoubleMetadata(grid.bandWidth));
    g->insertMeta("scene_scale", openvdb::DoubleMetadata(grid.sceneScale));
    g->insertMeta("units", openvdb::StringMetadata(grid.units));
    g->insertMeta("inside", openvdb::StringMetadata("f > iso"));
    g->insertMeta("inside_value", openvdb::FloatMetadata(grid.insideValue));
    g->insertMeta("outside_value", openvdb::FloatMetadata(grid.outsideValue));
    g->insertMeta("creator", openvdb::StringMetadata(kCreator));
    return g;
}

SampledGrid fromFloatGrid(const openvdb::FloatGrid& g) {
    SampledGrid grid;
    if (!readMeta<openvdb::DoubleMetadata>(g, "iso", grid.iso))
        throw IoError("", "grid '" + g.getName() +
                              "' has no 'iso' metadata (it was not written by blobtree)");
    const openvdb::math::Transform& xf = g.transform();
    openvdb::Vec3d vs = xf.voxelSize();
    if (!xf.isLinear() || vs[0] != vs[1] || vs[1] != vs[2] || !(vs[0] > 0))
        throw IoError("", "grid '" + g.getName() + "' has no uniform linear transform");
    grid.transform.voxelSize = vs[0];
    openvdb::Vec3d o = xf.indexToWorld(openvdb::Vec3d(0, 0, 0));
    grid.transform.origin = Vec3(o[0], o[1], o[2]);
    readMeta<openvdb::DoubleMetadata>(g, "band_width_voxels", grid.bandWidth);
    readMeta<openvdb::DoubleMetadata>(g, "scene_scale", grid.sceneScale);
    readMeta<openvdb::StringMetadata>(g, "units", grid.units);
    grid.outsideValue = g.background();
    bool haveInside = readMeta<openvdb::FloatMetadata>(g, "inside_value", grid.insideValue);

    const openvdb::FloatTree& tree = g.tree();
    grid.blocks.reserve(tree.leafCount());
    for (auto it = tree.cbeginLeaf(); it; ++it) {
        SampledGrid::Block b;
        const openvdb::Coord& org = it->origin();
        b.coord = blobtree::Coord(org.x() >> kBlockLog2, org.y() >> kBlockLog2, org.z() >> kBlockLog2);
        for (openvdb::Index i = 0; i < openvdb::Index(kBlockVoxels); ++i) {
            b.values[i] = it->getValue(i);
            b.setActive(int(i), it->isValueOn(i));
        }
        grid.blocks.push_back(b);
    }
    std::sort(grid.blocks.begin(), grid.blocks.end(),
              [](const SampledGrid::Block& a, const SampledGrid::Block& b) {
                  if (a.coord.x() != b.coord.x()) return a.coord.x() < b.coord.x();
                  if (a.coord.y() != b.coord.y()) return a.coord.y() < b.coord.y();
                  return a.coord.z() < b.coord.z();
              });
    // Tiles above iso are interior boxes (tiles are aligned to blocks)
    for (auto it = tree.cbeginValueAll(); it; ++it) {
        if (!it.isTileValue()) continue;
        float v = *it;
        if (!(Real(v) > grid.iso)) continue;
        if (!haveInside) {
            grid.insideValue = v;
            haveInside = true;
        }
        openvdb::CoordBBox bb;
        it.getBoundingBox(bb);
        BlockBox box;
        box.lo = blobtree::Coord(bb.min().x() >> kBlockLog2, bb.min().y() >> kBlockLog2,
                                 bb.min().z() >> kBlockLog2);
        box.hi = blobtree::Coord(bb.max().x() >> kBlockLog2, bb.max().y() >> kBlockLog2,
                                 bb.max().z() >> kBlockLog2);
        grid.interior.push_back(box);
    }
    std::sort(grid.interior.begin(), grid.interior.end(), [](const BlockBox& a, const BlockBox& b) {
        if (a.lo.x() != b.lo.x()) return a.lo.x() < b.lo.x();
        if (a.lo.y() != b.lo.y()) return a.lo.y() < b.lo.y();
        return a.lo.z() < b.lo.z();
    });
    grid.buildIndex();
    grid.stats.blocks = grid.blocks.size();
    grid.stats.activeVoxels = grid.activeVoxelCount();
    for (const BlockBox& b : grid.interior) grid.stats.interiorBlocks += b.count();
    return grid;
}

void writeVdb(const SampledGrid& grid, const std::string& path, const std::string& gridName) {
    AtomicFile out(path);
    AtomicFileBuf buffer(out);
    std::ostream os(&buffer);
    try {
        openvdb::FloatGrid::Ptr g = toFloatGrid(grid, gridName);
        openvdb::GridCPtrVec grids{g};
        ArchiveWriter().writeSeekable(os, grids);
    } catch (const openvdb::Exception& e) {
        if (buffer.error() == 0) throw IoError(path, "cannot write '" + path + "': " + e.what());
    }
    buffer.check(os, "OpenVDB's writer failed");
    out.commit();
}

SampledGrid readVdb(const std::string& path, const std::string& gridName) {
    initializeOpenVdb();
    try {
        openvdb::io::File file(path);
        file.open();
        if (!file.hasGrid(gridName)) {
            std::string names;
            for (auto it = file.beginName(); it != file.endName(); ++it)
                names += (names.empty() ? "" : ", ") + it.gridName();
            file.close();
            throw IoError(path, "'" + path + "' has no grid named '" + gridName + "'" +
                                    (names.empty() ? "" : " (it has: " + names + ")"));
        }
        openvdb::GridBase::Ptr base = file.readGrid(gridName);
        file.close();
        openvdb::FloatGrid::Ptr g = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
        if (!g) throw IoError(path, "grid '" + gridName + "' of '" + path + "' is not a float grid");
        try {
            return fromFloatGrid(*g);
        } catch (const IoError& e) {
            throw IoError(path, "'" + path + "': " + e.what());
        }
    } catch (const openvdb::Exception& e) {
        throw IoError(path, "cannot read '" + path + "': " + e.what());
    }
}

IndexedMesh vdbVolumeToMesh(const SampledGrid& grid, const VolumeMeshOptions& options,
                            VolumeMeshStats* stats) {
    if (!(options.adaptivity >= 0 && options.adaptivity <= 1))
        throw InvalidArgument("adaptivity", "the adaptivity must lie in [0, 1]");
    auto start = std::chrono::steady_clock::now();
    openvdb::FloatGrid::Ptr g = toFloatGrid(grid);
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*g, points, tris, quads, grid.iso, options.adaptivity,
                                 options.relaxDisorientedTriangles);

    // Convert: every polygon reversed (OpenVDB faces point to values above iso)
    IndexedMesh mesh;
    mesh.points.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
        mesh.points[i] = Vec3(points[i][0], points[i][1], points[i][2]);
    mesh.triangles.reserve(tris.size() + 2 * quads.size());
    for (const openvdb::Vec3I& t : tris) mesh.triangles.push_back({t[0], t[2], t[1]});
    for (const openvdb::Vec4I& q : quads) {
        // Split along the shorter diagonal
        const Vec3 &p0 = mesh.points[q[0]], &p1 = mesh.points[q[1]], &p2 = mesh.points[q[2]],
                   &p3 = mesh.points[q[3]];
        if ((p1 - p3).squaredNorm() < (p0 - p2).squaredNorm()) {
            mesh.triangles.push_back({q[0], q[3], q[1]});
            mesh.triangles.push_back({q[1], q[3], q[2]});
        } else {
            mesh.triangles.push_back({q[0], q[2], q[1]});
            mesh.triangles.push_back({q[0], q[3], q[2]});
        }
    }

    // Normals
    if (options.normalsFrom && options.normalsFrom->valid()) {
        const Program& program = *options.normalsFrom;
        mesh.normals.resize(mesh.points.size());
        tbb::enumerable_thread_specific<Evaluator> evaluators([&] { return Evaluator(program); });
        tbb::parallel_for(std::size_t(0), mesh.points.size(), [&](std::size_t i) {
            Vec3 grad;
            evaluators.local().valueAndGradient(mesh.points[i], grad);
            Real len = grad.norm();
            mesh.normals[i] = len > 0 && std::isfinite(len) ? Vec3(-grad / len) : Vec3::Zero();
        });
        std::vector<Vec3> fn;
        for (std::size_t i = 0; i < mesh.normals.size(); ++i)
            if (mesh.normals[i].squaredNorm() == 0) {
                if (fn.empty()) fn = faceAreaNormals(mesh);
                mesh.normals[i] = fn[i];
            }
    } else {
        mesh.normals = faceAreaNormals(mesh);
    }
    if (stats) {
        stats->quads = quads.size();
        stats->triangles = tris.size();
        stats->seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    return mesh;
}

}  // namespace blobtree
