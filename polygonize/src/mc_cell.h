#pragma once
// Marching cubes, one cell (not installed): the cube tables, the loops that the surface cuts
// through a cell's edges (face segments, ambiguous faces resolved by the asymptotic decider),
// and the triangulation of a loop by chords inside the cell.

#include <blobtree/fields/math.h>

#include <array>
#include <cstdint>
#include <vector>

namespace blobtree::detail::mc {

/// Cube tables. Corner c has offset (c & 1, (c >> 1) & 1, (c >> 2) & 1). Edge e runs along
/// axis edgeAxis[e] from corner edgeCorner[e][0] (lower) to edgeCorner[e][1].
struct CubeTables {
    int edgeAxis[12];
    int edgeCorner[12][2];
    int edgeOf[8][8];
    /// Faces (axis a, side s): corners counter-clockwise seen from outside the cube, the edge
    /// between consecutive corners, and the corners in the face's canonical (u, v) layout
    /// (u = (a + 1) % 3, v = (a + 2) % 3): q[0] = (0, 0), q[1] = (1, 0), q[2] = (0, 1),
    /// q[3] = (1, 1).
    int faceCorner[6][4];
    int faceEdge[6][4];
    int faceCanon[6][4];
    /// The face two edges share (-1 if none). Faces are numbered 2 a + s: odd ones are the
    /// cell's upper faces.
    int sharedFace[12][12];

    CubeTables();
};

const CubeTables& cubeTables();

// Grid point states
constexpr std::uint8_t kInside = 1;
constexpr std::uint8_t kKnown = 2;    // value sampled
constexpr std::uint8_t kMissing = 4;  // outside the region

/// The corners of one cell: state bits and f - iso (meaningful where kKnown is set).
struct CellCorners {
    std::uint8_t state[8];
    double value[8];
    /// Bit c set iff corner c is inside.
    int insideMask() const {
        int cube = 0;
        for (int c = 0; c < 8; ++c) cube |= (state[c] & kInside) ? (1 << c) : 0;
        return cube;
    }
    bool missing() const {
        bool m = false;
        for (int c = 0; c < 8; ++c) m |= (state[c] & kMissing) != 0;
        return m;
    }
};

/// The surface's segments on the cell's faces: next[entry edge] = exit edge, inside on the
/// right, -1 for edges without a crossing. A face with two crossings has one segment; an
/// ambiguous face (four crossings) is split by the asymptotic decider on its canonical corners
/// (Nielson & Hamann, Vis 1991), separated if a corner value is unknown.
/// @return the number of ambiguous faces.
int faceSegments(const CellCorners& corners, int next[12]);

/// A closed chain of cell edges: one surface piece in the cell.
struct CellLoop {
    int n = 0;
    int edge[12];
};

/// The loops of the segments @p next, each starting at its lowest edge, in the order of those
/// edges. @return the number of loops (at most 4).
int cellLoops(const int next[12], CellLoop loops[4]);

/// The loops of a cell by its inside mask (bit c set iff corner c is inside), for the masks
/// without an ambiguous face: their face segments depend on the corners' signs only.
struct CubeCase {
    bool ambiguous = false;  ///< a face has four crossings: use faceSegments on the values
    int nLoops = 0;
    CellLoop loops[4];
};

/// The 256 cases, as faceSegments and cellLoops give them.
const CubeCase* cubeCases();

/// Triangles of a loop with vertices @p pos (in loop order) on the cube edges @p cubeEdge,
/// written as loop positions: a triangle as is; a quadrilateral by its shorter allowed
/// diagonal; longer loops (and quadrilaterals without an allowed diagonal) by the minimum total
/// chord length triangulation (triangulateLoop). False if the loop has no triangulation by
/// chords (it then needs a centre vertex).
bool triangulateCellLoop(int n, const int* cubeEdge, const Vec3* pos,
                         std::vector<std::array<int, 3>>& out);

/// Minimum total chord length triangulation of a loop. A chord between vertices on two edges
/// of one cell face lies in that face, where the neighbouring cell could make the same chord
/// (an edge of four triangles): such chords are allowed on the cell's upper faces only, so
/// of the two cells sharing a face only the lower one may use them. Appends triangles as loop
/// positions; false if no triangulation exists.
bool triangulateLoop(int n, const int* cubeEdge, const Vec3* pos,
                     std::vector<std::array<int, 3>>& out);

}  // namespace blobtree::detail::mc
