#include <blobtree/raymarch/csg_scene.h>
#include <blobtree/raymarch/render.h>

#include <blobtree/detail/parallel.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <stdexcept>

namespace blobtree {

namespace {

/// A camera's basis and image-plane scale, computed once for every ray of an image.
struct CameraRays {
    CameraRays(const PinholeCamera& c, int width, int height) : eye(c.eye), w(width), h(height) {
        forward = (c.target - c.eye).normalized();
        right = forward.cross(c.up).normalized();
        trueUp = right.cross(forward);
        tanHalf = std::tan(0.5 * c.fovDeg * kPi / 180);
        aspect = Real(width) / Real(height);
    }
    /// The direction's terms from image position x and y (pixels): a ray's direction is
    /// (forward + column term) + row term.
    Vec3 columnTerm(Real x) const {
        Real sx = (2 * x / w - 1) * tanHalf * aspect;
        return sx * right;
    }
    Vec3 rowTerm(Real y) const {
        Real sy = (1 - 2 * y / h) * tanHalf;
        return sy * trueUp;
    }
    Ray ray(const Vec3& columnTerm, const Vec3& rowTerm) const {
        return Ray(eye, forward + columnTerm + rowTerm);
    }
    Ray ray(Real x, Real y) const { return ray(columnTerm(x), rowTerm(y)); }
    Vec3 eye, forward, right, trueUp;
    Real tanHalf, aspect;
    int w, h;
};

}  // namespace

Ray PinholeCamera::ray(Real x, Real y, int width, int height) const {
    return CameraRays(*this, width, height).ray(x, y);
}

namespace {

struct ThreadState {
    ThreadState(const Program& p, const IntersectOptions& o, const std::shared_ptr<const CsgScene>& csg)
        : intersector(p, o, csg) {}
    BlobIntersector intersector;
    std::size_t rays = 0, hits = 0, shadowRays = 0;
};

Vec3 shade(ThreadState& ts, const RenderSettings& s, const std::vector<RenderLight>& lights,
           const Ray& ray) {
    BlobHit hit;
    ++ts.rays;
    if (!ts.intersector.closestHit(ray, 0, kInfinity, hit)) return s.background;
    ++ts.hits;
    const RenderMaterial& m = s.material;
    Vec3 n = hit.n;
    Vec3 v = -ray.d.normalized();
    if (n.dot(v) < 0) n = -n;  // seen from inside (an open or clipped surface)
    Vec3 c = m.ambient * m.color;
    for (const RenderLight& l : lights) {
        Vec3 toLight;
        Real tMax;
        if (l.type == RenderLight::Type::Point) {
            toLight = l.position - hit.p;
            tMax = 1;
        } else {
            toLight = -l.direction.normalized();
            tMax = kInfinity;
        }
        Vec3 ldir = toLight.normalized();
        Real ndl = n.dot(ldir);
        if (ndl <= 0) continue;
        if (s.shadows) {
            ++ts.shadowRays;
            Ray shadow(BlobIntersector::offsetOrigin(hit, ldir), toLight);
            if (ts.intersector.anyHit(shadow, 0, tMax)) continue;
        }
        Vec3 h = (ldir + v).normalized();
        Real spec = std::pow(std::max(Real(0), n.dot(h)), m.shininess);
        c += l.intensity * l.color.cwiseProduct(ndl * m.color + m.specular * spec * Vec3::Ones());
    }
    return c;
}

}  // namespace

Image render(const Program& program, const RenderSettings& s, RenderStats* stats) {
    if (s.width <= 0 || s.height <= 0 || s.width > 65536 || s.height > 65536)
        throw std::invalid_argument("image size must be between 1 and 65536 pixels per side");
    if (s.samples < 1 || s.samples > 16)
        throw std::invalid_argument("samples must be between 1 and 16");
    Vec3 view = s.camera.target - s.camera.eye;
    if (!allFinite(view) || !(view.norm() > 0) || !(view.cross(s.camera.up).norm() > 1e-12 * view.norm() * s.camera.up.norm()))
        throw std::invalid_argument("degenerate camera (eye at target, or up parallel to the view)");
    if (!(s.camera.fovDeg > 0 && s.camera.fovDeg < 180))
        throw std::invalid_argument("fov_deg must be in (0, 180)");
    auto start = std::chrono::steady_clock::now();

    std::vector<RenderLight> lights = s.lights;
    if (lights.empty()) {
        RenderLight l;
        l.type = RenderLight::Type::Directional;
        Vec3 f = view.normalized();
        Vec3 right = f.cross(s.camera.up).normalized();
        l.direction = (f - 0.6 * s.camera.up.normalized() + 0.4 * right).normalized();
        lights.push_back(l);
    }

    Image img;
    img.width = s.width;
    img.height = s.height;
    img.rgb.resize(std::size_t(s.width) * s.height * 3);  // every pixel is written below

    const int tile = 16;
    const int tilesX = (s.width + tile - 1) / tile, tilesY = (s.height + tile - 1) / tile;
    const int nTiles = tilesX * tilesY;
    std::atomic<int> done{0};
    std::mutex progressMutex;
    // The CSG plan (if the tree has one) is built once and shared by the threads
    std::shared_ptr<const CsgScene> csg;
    if (s.intersect.method == IntersectMethod::Auto || s.intersect.method == IntersectMethod::Exact)
        csg = CsgScene::build(program);
    detail::ThreadLocal<ThreadState> states([&] { return ThreadState(program, s.intersect, csg); });
    const CameraRays camera(s.camera, s.width, s.height);

    // Sample k of a pixel along an axis at (k + 0.5) / samples from its corner
    const int n = s.samples;
    Real offset[16];
    for (int k = 0; k < n; ++k) offset[k] = (k + 0.5) / n;

    auto renderTile = [&](int ti) {
        ThreadState& ts = states.local();
        int x0 = (ti % tilesX) * tile, y0 = (ti / tilesX) * tile;
        int x1 = std::min(x0 + tile, s.width), y1 = std::min(y0 + tile, s.height);
        // The direction terms of the tile's sample columns and rows
        Vec3 columns[tile * 16], rows[16];
        for (int x = x0; x < x1; ++x)
            for (int k = 0; k < n; ++k)
                columns[(x - x0) * n + k] = camera.columnTerm(x + offset[k]);
        for (int y = y0; y < y1; ++y) {
            for (int k = 0; k < n; ++k) rows[k] = camera.rowTerm(y + offset[k]);
            float* p = &img.rgb[3 * (std::size_t(y) * s.width + x0)];
            for (int x = x0; x < x1; ++x, p += 3) {
                const Vec3* column = &columns[(x - x0) * n];
                // The samples' mean, summed row by row
                Vec3 c = shade(ts, s, lights, camera.ray(column[0], rows[0]));
                for (int sy = 0; sy < n; ++sy)
                    for (int sx = sy == 0 ? 1 : 0; sx < n; ++sx)
                        c += shade(ts, s, lights, camera.ray(column[sx], rows[sy]));
                if (n > 1) c /= Real(n * n);
                p[0] = float(c.x());
                p[1] = float(c.y());
                p[2] = float(c.z());
            }
        }
        int d = ++done;
        if (s.progress) {
            std::lock_guard<std::mutex> lock(progressMutex);
            s.progress(double(d) / nTiles);
        }
    };

    const int threads = s.threads > 0 ? s.threads : detail::defaultConcurrency();
    if (threads == 1) {
        for (int ti = 0; ti < nTiles; ++ti) renderTile(ti);
    } else {
        detail::runWithThreads(s.threads, [&] { detail::parallelFor(0, nTiles, renderTile); });
    }

    if (stats) {
        *stats = RenderStats();
        for (const ThreadState& ts : states) {
            stats->rays += ts.rays;
            stats->primaryHits += ts.hits;
            stats->shadowRays += ts.shadowRays;
            stats->evaluations += ts.intersector.stats().evaluations;
        }
        stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    return img;
}

}  // namespace blobtree
