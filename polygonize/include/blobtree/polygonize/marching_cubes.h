#pragma once
/// @file marching_cubes.h
/// Our polygonizer: marching cubes (Lorensen & Cline, SIGGRAPH 1987) straight from the field,
/// over sparse blocks of 8^3 cells, without a dense grid.
///
/// - Blocks: an interval-bound octree descent (as in sampling.h) keeps the blocks whose cells
///   may hold the surface; each is evaluated in double on the program specialised to its cells
///   (one batch per block), in parallel.
/// - Topology: every grid point has one sign, inside iff f > iso (a point with f == iso is
///   outside), taken from its block's sample, or, for a point of a block the bounds skipped,
///   from one evaluation at that block's first voxel (the bound says the whole block has that
///   sign). Cell polygons are built from face segments: a face with two crossings has one
///   segment; an ambiguous face (diagonal corners inside) is resolved by the asymptotic decider
///   on its four corner values (Nielson & Hamann, "The asymptotic decider", Vis 1991), which
///   both cells sharing the face compute identically. Segments chain into closed loops, one
///   per surface piece in the cell. Since each face is split the same way from both sides,
///   the surface is watertight, and each vertex's triangles form a single disc: closed
///   surfaces give closed 2-manifold meshes (the same guarantee as a topologically consistent
///   case table, Montani, Scateni & Scopigno, The Visual Computer 10(6), 1994).
/// - Loops are triangulated inside the cell, choosing the shortest total chord length
///   (dynamic programming). A chord between vertices on two edges of one cell face lies in
///   that face, where the neighbouring cell could make the same chord: such chords are allowed
///   on the cell's upper faces only, so one of the two cells sharing a face may use them. A loop
///   without a triangulation (none in 400 random trees in the tests) would be fanned around a
///   centre vertex, placed on the surface along the loop's normal through its centroid.
/// - Vertices: one per grid edge with a sign change, shared by the four cells around the edge
///   (edge-keyed, owned by the block of the edge's lower end), placed on the surface by a
///   bracketed root search on f along the edge (the bracket always holds the sign change of
///   the samples; their linear interpolation is only the first guess): regula falsi with the
///   Anderson-Bjorck modification (BIT 13, 1973), on all edges of a block in lock step so that
///   the field is evaluated in batches, then checked with the gradient at the vertex, and
///   finished by safeguarded Newton-bisection (pbrt-v4's NewtonBisection) where the Newton
///   step there still exceeds the tolerance. Normals are -grad f / |grad f| at the vertex.
/// - Output is deterministic (independent of the thread count).
///
/// Accuracy: at an edge vertex the Newton step along the edge is below tolerance * h (or the
/// bracket is shorter than that), so the vertex lies within about tolerance * h of the surface
/// (measured: 5e-11 h with the default 1e-10).

#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/grid.h>
#include <blobtree/polygonize/indexed_mesh.h>

#include <cstddef>

namespace blobtree {

struct MarchingCubesOptions {
    /// Voxel size (cell edge length), region, memory budget and threads. The default region
    /// is the solid's bounds grown by 2 voxels.
    GridOptions grid;
    /// Root search along an edge stops when the step or the bracket is shorter than
    /// tolerance * h.
    Real tolerance = 1e-10;
    /// Iterations of the batched secant search per vertex at most. A vertex that search leaves
    /// short of the tolerance is finished by Newton-bisection (refineRoot in
    /// blobtree/fields/roots.h), which stops by its own rule.
    int maxIterations = 64;
    /// Vertex normals from central differences (Evaluator::centralGradient) instead of the
    /// analytic gradient.
    bool centralNormals = false;
};

struct MarchingCubesStats {
    std::size_t blocks = 0;           ///< blocks of 8^3 cells processed
    std::size_t regionBlocks = 0;     ///< blocks in the region
    std::size_t boundsEvaluated = 0;  ///< interval bounds computed to select blocks
    std::size_t cells = 0;            ///< cells holding part of the surface
    std::size_t ambiguousFaces = 0;   ///< cell faces resolved by the asymptotic decider
    std::size_t edgeVertices = 0;     ///< vertices on grid edges
    std::size_t centreVertices = 0;   ///< loops triangulated around a centre vertex
    /// Vertices on edges whose owning block was skipped by the interval bounds (0 unless a
    /// bound is wrong; such vertices are still shared, the mesh stays watertight).
    std::size_t orphanVertices = 0;
    std::size_t evaluations = 0;      ///< field values and gradients computed
    std::size_t rootIterations = 0;   ///< root search steps over all vertices
    /// Edge vertices the batched secant search left short of the tolerance (where the field
    /// is not smooth), finished by Newton-bisection.
    std::size_t polishedVertices = 0;
    double selectSeconds = 0;
    double sampleSeconds = 0;
    double vertexSeconds = 0;
    double triangleSeconds = 0;
};

/// Polygonizes {f = iso} of @p program. Throws InvalidArgument for bad options,
/// ResourceLimitError if the blocks would exceed options.grid.maxMemory or the index range,
/// CancelledError if @p progress returns false. An empty solid gives an empty mesh.
IndexedMesh marchingCubes(const Program& program, const MarchingCubesOptions& options = {},
                          MarchingCubesStats* stats = nullptr,
                          const ProgressCallback& progress = {});

}  // namespace blobtree
