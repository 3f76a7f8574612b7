#include "mc_cell.h"

namespace blobtree::detail::mc {

CubeTables::CubeTables() {
    for (auto& row : edgeOf)
        for (int& v : row) v = -1;
    int e = 0;
    for (int a = 0; a < 3; ++a) {
        int u = (a + 1) % 3, v = (a + 2) % 3;
        for (int k = 0; k < 4; ++k) {
            int c0 = ((k & 1) << u) | (((k >> 1) & 1) << v);
            int c1 = c0 | (1 << a);
            edgeAxis[e] = a;
            edgeCorner[e][0] = c0;
            edgeCorner[e][1] = c1;
            edgeOf[c0][c1] = edgeOf[c1][c0] = e;
            ++e;
        }
    }
    int f = 0;
    for (int a = 0; a < 3; ++a) {
        int u = (a + 1) % 3, v = (a + 2) % 3;
        for (int s = 0; s < 2; ++s) {
            int base = s << a;
            int q00 = base, q10 = base | (1 << u), q01 = base | (1 << v),
                q11 = base | (1 << u) | (1 << v);
            faceCanon[f][0] = q00;
            faceCanon[f][1] = q10;
            faceCanon[f][2] = q01;
            faceCanon[f][3] = q11;
            // (0,0), (1,0), (1,1), (0,1) is counter-clockwise about +e_a (e_u x e_v = e_a)
            int ccw[4] = {q00, q10, q11, q01};
            for (int i = 0; i < 4; ++i) faceCorner[f][i] = s == 1 ? ccw[i] : ccw[(4 - i) % 4];
            for (int i = 0; i < 4; ++i)
                faceEdge[f][i] = edgeOf[faceCorner[f][i]][faceCorner[f][(i + 1) % 4]];
            ++f;
        }
    }
    for (auto& row : sharedFace)
        for (int& v : row) v = -1;
    for (int g = 0; g < 6; ++g)
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j)
                if (i != j) sharedFace[faceEdge[g][i]][faceEdge[g][j]] = g;
}

const CubeTables& cubeTables() {
    static const CubeTables t;
    return t;
}

int faceSegments(const CellCorners& corners, int next[12]) {
    const CubeTables& T = cubeTables();
    const std::uint8_t* st = corners.state;
    const double* val = corners.value;
    int ambiguous = 0;
    for (int e = 0; e < 12; ++e) next[e] = -1;
    for (int f = 0; f < 6; ++f) {
        bool in[4];
        int crossings = 0;
        for (int k = 0; k < 4; ++k) in[k] = st[T.faceCorner[f][k]] & kInside;
        for (int k = 0; k < 4; ++k) crossings += in[k] != in[(k + 1) % 4];
        if (crossings == 2) {
            int entry = -1, exit = -1;
            for (int k = 0; k < 4; ++k) {
                if (!in[k] && in[(k + 1) % 4]) entry = T.faceEdge[f][k];
                if (in[k] && !in[(k + 1) % 4]) exit = T.faceEdge[f][k];
            }
            next[entry] = exit;
        } else if (crossings == 4) {
            // Ambiguous face: asymptotic decider on the canonical corners
            ++ambiguous;
            const int* q = T.faceCanon[f];
            bool known = true;
            for (int k = 0; k < 4; ++k) known &= (st[q[k]] & kKnown) != 0;
            bool connected = false;
            if (known) {
                Real det = differenceOfProducts(val[q[0]], val[q[3]], val[q[1]], val[q[2]]);
                connected = (st[q[0]] & kInside) ? det > 0 : det < 0;
            }
            for (int k = 0; k < 4; ++k) {
                if (!in[k]) continue;
                int entry = T.faceEdge[f][(k + 3) % 4];
                next[entry] = connected ? T.faceEdge[f][(k + 2) % 4] : T.faceEdge[f][k];
            }
        }
    }
    return ambiguous;
}

int cellLoops(const int next[12], CellLoop loops[4]) {
    bool visited[12] = {};
    int count = 0;
    for (int e0 = 0; e0 < 12; ++e0) {
        if (next[e0] < 0 || visited[e0]) continue;
        CellLoop& loop = loops[count++];
        loop.n = 0;
        for (int e = e0; !visited[e]; e = next[e]) {
            visited[e] = true;
            loop.edge[loop.n++] = e;
        }
    }
    return count;
}

const CubeCase* cubeCases() {
    static const std::array<CubeCase, 256> cases = [] {
        std::array<CubeCase, 256> t;
        for (int cube = 0; cube < 256; ++cube) {
            CellCorners corners;
            for (int c = 0; c < 8; ++c) {
                const bool in = (cube >> c) & 1;
                corners.state[c] = std::uint8_t(kKnown | (in ? kInside : 0));
                corners.value[c] = in ? 1 : -1;
            }
            int next[12];
            CubeCase& cc = t[std::size_t(cube)];
            cc.ambiguous = faceSegments(corners, next) > 0;
            if (!cc.ambiguous) cc.nLoops = cellLoops(next, cc.loops);
        }
        return t;
    }();
    return cases.data();
}

bool triangulateCellLoop(int n, const int* cubeEdge, const Vec3* pos,
                         std::vector<std::array<int, 3>>& out) {
    out.clear();
    if (n == 3) {
        out.push_back({0, 1, 2});
        return true;
    }
    if (n == 4) {
        // The shorter allowed diagonal
        const CubeTables& T = cubeTables();
        int f02 = T.sharedFace[cubeEdge[0]][cubeEdge[2]];
        int f13 = T.sharedFace[cubeEdge[1]][cubeEdge[3]];
        bool ok02 = f02 < 0 || (f02 & 1), ok13 = f13 < 0 || (f13 & 1);
        if (ok02 && (!ok13 || (pos[0] - pos[2]).squaredNorm() <= (pos[1] - pos[3]).squaredNorm())) {
            out.push_back({0, 1, 2});
            out.push_back({0, 2, 3});
            return true;
        }
        if (ok13) {
            out.push_back({1, 2, 3});
            out.push_back({1, 3, 0});
            return true;
        }
    }
    return triangulateLoop(n, cubeEdge, pos, out);
}

bool triangulateLoop(int n, const int* cubeEdge, const Vec3* pos,
                     std::vector<std::array<int, 3>>& out) {
    const CubeTables& T = cubeTables();
    constexpr Real kInf = kInfinity;
    Real cost[12][12];
    int split[12][12];
    auto chord = [&](int i, int j) -> Real {
        bool side = (j == i + 1) || (i == 0 && j == n - 1);
        if (side) return 0;
        int f = T.sharedFace[cubeEdge[i]][cubeEdge[j]];
        if (f >= 0 && (f & 1) == 0) return kInf;
        return (pos[i] - pos[j]).norm();
    };
    for (int len = 1; len < n; ++len)
        for (int i = 0; i + len < n; ++i) {
            int j = i + len;
            if (len == 1) {
                cost[i][j] = 0;
                continue;
            }
            Real best = kInf;
            int bestK = -1;
            Real w = chord(i, j);
            if (w < kInf) {
                for (int k = i + 1; k < j; ++k) {
                    Real c = cost[i][k] + cost[k][j];
                    if (c < best) {
                        best = c;
                        bestK = k;
                    }
                }
            }
            cost[i][j] = bestK >= 0 ? best + w : kInf;
            split[i][j] = bestK;
        }
    if (!(cost[0][n - 1] < kInf)) return false;
    // Reconstruct
    int stack[24][2];
    int top = 0;
    stack[top][0] = 0;
    stack[top][1] = n - 1;
    ++top;
    while (top > 0) {
        --top;
        int i = stack[top][0], j = stack[top][1];
        if (j - i < 2) continue;
        int k = split[i][j];
        out.push_back({i, k, j});
        stack[top][0] = i;
        stack[top][1] = k;
        ++top;
        stack[top][0] = k;
        stack[top][1] = j;
        ++top;
    }
    return true;
}

}  // namespace blobtree::detail::mc
