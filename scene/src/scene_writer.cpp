/// Scene writing: Tree -> JSON text, iteratively, with shared subtrees as definitions.

#include <blobtree/scene/scene.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include <blobtree/io/file.h>

namespace blobtree {

namespace {

/// Levels deeper than this are written without line breaks (indentation would grow
/// quadratically with the depth of a long chain).
constexpr int kPrettyDepth = 24;

void appendNumber(std::string& out, Real v) {
    if (v == 0 && std::signbit(v)) {
        out += "-0.0";  // "-0" would read back as the integer 0
        return;
    }
    char buf[64];
    std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

void appendString(std::string& out, const std::string& s) { out += nlohmann::json(s).dump(); }

template <typename Container>
void appendNumbers(std::string& out, const Container& values) {
    out += '[';
    bool first = true;
    for (Real v : values) {
        if (!first) out += ", ";
        first = false;
        appendNumber(out, v);
    }
    out += ']';
}

void appendVec3(std::string& out, const Vec3& v) {
    appendNumbers(out, std::array<Real, 3>{v[0], v[1], v[2]});
}

/// True if @p s can be written as a JSON string (valid UTF-8).
bool writableName(const std::string& s) {
    if (s.empty()) return false;
    try {
        (void)nlohmann::json(s).dump();
        return true;
    } catch (const nlohmann::json::exception&) {
        return false;
    }
}

class SceneWriter {
  public:
    explicit SceneWriter(const Scene& scene) : m_scene(scene) {}

    std::string write() {
        if (!m_scene.root.valid()) throw std::invalid_argument("writeScene: the scene has no root");
        nameDefinitions();
        countUses();
        nameSharedNodes();
        orderDefinitions();

        m_out += "{\n  \"version\": 1,\n  \"iso\": ";
        appendNumber(m_out, m_scene.params.iso);
        m_out += ",\n  \"cutoff\": ";
        appendNumber(m_out, m_scene.params.cutoff);
        if (!m_order.empty() || !m_aliases.empty()) {
            m_out += ",\n  \"definitions\": {";
            bool first = true;
            for (const Node* n : m_order) {
                m_out += first ? "\n    " : ",\n    ";
                first = false;
                appendString(m_out, m_names.at(n));
                m_out += ": ";
                writeNode(n, 2);
            }
            for (const auto& alias : m_aliases) {
                m_out += first ? "\n    " : ",\n    ";
                first = false;
                appendString(m_out, alias.first);
                m_out += ": {\"type\": \"ref\", \"name\": ";
                appendString(m_out, alias.second);
                m_out += '}';
            }
            m_out += "\n  }";
        }
        m_out += ",\n  \"root\": ";
        const Node* root = m_scene.root.id();
        if (m_names.count(root)) {
            writeRef(root);
        } else {
            writeNode(root, 1);
        }
        writeSettings();
        m_out += "\n}\n";
        return std::move(m_out);
    }

  private:
    /// Names from Scene::definitions; a second entry for the same node becomes an alias.
    void nameDefinitions() {
        for (const auto& def : m_scene.definitions) {
            if (!def.second.valid()) continue;
            const Node* n = def.second.id();
            std::string name = def.first;
            if (!writableName(name) || m_taken.count(name)) name = freshName(*n);
            auto it = m_names.find(n);
            if (it != m_names.end()) {
                m_aliases.emplace_back(name, it->second);
            } else {
                m_names.emplace(n, name);
            }
            m_taken.insert(name);
            m_starts.push_back(n);
        }
        m_starts.push_back(m_scene.root.id());
    }

    /// Parents of each node (a node used twice by one parent counts twice).
    void countUses() {
        std::vector<const Node*> stack;
        std::unordered_set<const Node*> seen;
        for (const Node* s : m_starts) {
            if (seen.insert(s).second) stack.push_back(s);
        }
        while (!stack.empty()) {
            const Node* n = stack.back();
            stack.pop_back();
            for (const Tree& c : n->children) {
                const Node* cn = c.id();
                if (++m_uses[cn] == 1 && seen.insert(cn).second) stack.push_back(cn);
            }
        }
    }

    void nameSharedNodes() {
        // Visit in a deterministic order (depth-first from the starts) for stable names
        std::vector<const Node*> stack(m_starts.rbegin(), m_starts.rend());
        std::unordered_set<const Node*> seen;
        while (!stack.empty()) {
            const Node* n = stack.back();
            stack.pop_back();
            if (!seen.insert(n).second) continue;
            auto uses = m_uses.find(n);
            if (uses != m_uses.end() && uses->second > 1 && !m_names.count(n)) {
                std::string name = n->name;
                if (!writableName(name) || m_taken.count(name)) name = freshName(*n);
                m_taken.insert(name);
                m_names.emplace(n, name);
            }
            for (std::size_t i = n->children.size(); i-- > 0;) stack.push_back(n->children[i].id());
        }
    }

    std::string freshName(const Node& n) {
        std::string base = kindName(n);
        while (true) {
            std::string name = base + "_" + std::to_string(++m_counter);
            if (!m_taken.count(name)) return name;
        }
    }

    /// Named nodes in post-order: every definition after the definitions it uses.
    void orderDefinitions() {
        struct Item {
            const Node* node;
            std::size_t next;
        };
        std::unordered_set<const Node*> seen;
        std::vector<Item> stack;
        for (const Node* s : m_starts) {
            if (!seen.insert(s).second) continue;
            stack.push_back(Item{s, 0});
            while (!stack.empty()) {
                Item& top = stack.back();
                if (top.next < top.node->children.size()) {
                    const Node* c = top.node->children[top.next++].id();
                    if (seen.insert(c).second) stack.push_back(Item{c, 0});
                    continue;
                }
                if (m_names.count(top.node)) m_order.push_back(top.node);
                stack.pop_back();
            }
        }
    }

    void newline(int depth) {
        if (depth > kPrettyDepth) return;
        m_out += '\n';
        m_out.append(static_cast<std::size_t>(2 * depth), ' ');
    }

    /// Appends ", "KEY": ", the start of a member after the first.
    void appendKey(const char* key) {
        m_out += ", \"";
        m_out += key;
        m_out += "\": ";
    }
    void numberField(const char* key, Real v) {
        appendKey(key);
        appendNumber(m_out, v);
    }
    void vec3Field(const char* key, const Vec3& v) {
        appendKey(key);
        appendVec3(m_out, v);
    }

    void writeRef(const Node* n) {
        m_out += "{\"type\": \"ref\", \"name\": ";
        appendString(m_out, m_names.at(n));
        m_out += '}';
    }

    void writeKernel(const Primitive& p) {
        numberField("radius", p.radius);
        numberField("strength", p.strength);
        m_out += ", \"kernel\": \"";
        m_out += sceneKernelName(p.kernel.type);
        m_out += '"';
        if (p.kernel.type == KernelType::Poly) {
            m_out += ", \"exponent\": " + std::to_string(p.kernel.exponent);
        } else if (p.kernel.type == KernelType::Blinn) {
            numberField("blobbiness", p.kernel.blobbiness);
        }
    }

    void writePoints(const std::vector<Vec3>& points) {
        m_out += '[';
        for (std::size_t i = 0; i < points.size(); ++i) {
            if (i) m_out += ", ";
            appendVec3(m_out, points[i]);
        }
        m_out += ']';
    }

    void writePrimitive(const Primitive& p) {
        m_out += "{\"type\": \"";
        m_out += sceneSkeletonName(p.skeletonType());
        m_out += '"';
        std::visit(
            [&](const auto& s) {
                using S = std::decay_t<decltype(s)>;
                if constexpr (std::is_same_v<S, PointSkeleton>) {
                    vec3Field("center", s.center);
                } else if constexpr (std::is_same_v<S, SegmentSkeleton>) {
                    vec3Field("a", s.a);
                    vec3Field("b", s.b);
                } else if constexpr (std::is_same_v<S, TriangleSkeleton>) {
                    appendKey("vertices");
                    writePoints({s.a, s.b, s.c});
                } else if constexpr (std::is_same_v<S, PolygonSkeleton>) {
                    appendKey("vertices");
                    writePoints(s.vertices);
                } else if constexpr (std::is_same_v<S, CircleSkeleton>) {
                    vec3Field("center", s.center);
                    vec3Field("normal", s.normal);
                    numberField("circle_radius", s.radius);
                } else if constexpr (std::is_same_v<S, BoxSkeleton>) {
                    vec3Field("min", s.lo);
                    vec3Field("max", s.hi);
                }
            },
            p.skeleton);
        writeKernel(p);
        m_out += '}';
    }

    void writeShape(const ImplicitShape& s) {
        m_out += "{\"type\": \"";
        m_out += sceneShapeName(s.type);
        m_out += '"';
        switch (s.type) {
            case ShapeType::Sphere:
                vec3Field("center", s.center);
                numberField("radius", s.radius);
                break;
            case ShapeType::Cube:
                vec3Field("min", s.lo);
                vec3Field("max", s.hi);
                break;
            case ShapeType::Torus:
                numberField("major", s.major);
                numberField("minor", s.minor);
                break;
            case ShapeType::Cylinder:
                numberField("radius", s.radius);
                break;
            case ShapeType::Paraboloid:
            case ShapeType::Hyperboloid:
                break;
            case ShapeType::Quadric:
                appendKey("coefficients");
                appendNumbers(m_out, s.coefficients);
                break;
            case ShapeType::Superellipsoid:
                appendKey("exponents");
                appendNumbers(m_out, std::array<Real, 2>{s.exponents[0], s.exponents[1]});
                break;
            case ShapeType::Supertoroid:
                numberField("major", s.major);
                numberField("minor", s.minor);
                appendKey("exponents");
                appendNumbers(m_out, std::array<Real, 2>{s.exponents[0], s.exponents[1]});
                break;
            case ShapeType::Ratioquadric:
                vec3Field("exponents", s.exponents);
                break;
            case ShapeType::Polynomial:
                m_out += ", \"terms\": [";
                for (std::size_t i = 0; i < s.terms.size(); ++i) {
                    const PolynomialTerm& t = s.terms[i];
                    if (i) m_out += ", ";
                    m_out += '[';
                    appendNumber(m_out, t.c);
                    m_out += ", " + std::to_string(t.i) + ", " + std::to_string(t.j) + ", " +
                             std::to_string(t.k) + ']';
                }
                m_out += ']';
                break;
        }
        m_out += '}';
    }

    void writeMatrix(const Affine& m) {
        m_out += '[';
        for (int i = 0; i < 3; ++i) {
            m_out += '[';
            for (int j = 0; j < 3; ++j) {
                appendNumber(m_out, m.A(i, j));
                m_out += ", ";
            }
            appendNumber(m_out, m.b[i]);
            m_out += "], ";
        }
        m_out += "[0, 0, 0, 1]]";
    }

    static const char* operatorName(NodeType t) {
        switch (t) {
            case NodeType::Sum:
                return "sum";
            case NodeType::Max:
                return "max";
            case NodeType::Min:
                return "min";
            case NodeType::Difference:
                return "difference";
            case NodeType::Transform:
                return "transform";
            default:
                return "?";
        }
    }

    /// Writes @p top's body; named descendants are written as refs. Iterative.
    void writeNode(const Node* top, int depth0) {
        struct Item {
            const Node* node;
            std::size_t next;
            int depth;
            bool opened;
        };
        std::vector<Item> stack;
        stack.push_back(Item{top, 0, depth0, false});
        while (!stack.empty()) {
            Item& it = stack.back();
            const Node& n = *it.node;
            bool isTransform = n.type == NodeType::Transform;
            if (!it.opened) {
                if (it.node != top && m_names.count(it.node)) {
                    writeRef(it.node);
                    stack.pop_back();
                    continue;
                }
                if (n.type == NodeType::Primitive) {
                    writePrimitive(n.primitive());
                    stack.pop_back();
                    continue;
                }
                if (n.type == NodeType::Implicit) {
                    writeShape(n.shape());
                    stack.pop_back();
                    continue;
                }
                m_out += '{';
                newline(it.depth + 1);
                m_out += "\"type\": \"";
                m_out += operatorName(n.type);
                m_out += "\",";
                newline(it.depth + 1);
                if (isTransform) {
                    m_out += "\"matrix\": ";
                    writeMatrix(n.transform().worldFromChild);
                    m_out += ',';
                    newline(it.depth + 1);
                    m_out += "\"child\": ";
                } else {
                    m_out += "\"children\": [";
                }
                it.opened = true;
            }
            if (it.next < n.children.size()) {
                if (!isTransform) {
                    if (it.next > 0) m_out += ',';
                    newline(it.depth + 2);
                }
                const Node* child = n.children[it.next].id();
                int childDepth = it.depth + (isTransform ? 1 : 2);
                ++it.next;
                stack.push_back(Item{child, 0, childDepth, false});  // invalidates it
                continue;
            }
            if (!isTransform) {
                newline(it.depth + 1);
                m_out += ']';
            }
            newline(it.depth);
            m_out += '}';
            stack.pop_back();
        }
    }

    void writeSettings() {
        if (m_scene.camera) {
            const Camera& c = *m_scene.camera;
            m_out += ",\n  \"camera\": {\"eye\": ";
            appendVec3(m_out, c.eye);
            vec3Field("target", c.target);
            vec3Field("up", c.up);
            numberField("fov_deg", c.fovDeg);
            m_out += '}';
        }
        if (!m_scene.lights.empty()) {
            m_out += ",\n  \"lights\": [";
            for (std::size_t i = 0; i < m_scene.lights.size(); ++i) {
                const Light& l = m_scene.lights[i];
                m_out += i ? ",\n    " : "\n    ";
                if (l.type == LightType::Point) {
                    m_out += "{\"type\": \"point\", \"position\": ";
                    appendVec3(m_out, l.position);
                } else {
                    m_out += "{\"type\": \"directional\", \"direction\": ";
                    appendVec3(m_out, l.direction);
                }
                numberField("intensity", l.intensity);
                vec3Field("color", l.color);
                m_out += '}';
            }
            m_out += "\n  ]";
        }
        m_out += ",\n  \"image\": {\"width\": " + std::to_string(m_scene.image.width) +
                 ", \"height\": " + std::to_string(m_scene.image.height) + "}";
        m_out += ",\n  \"material\": {\"color\": ";
        appendVec3(m_out, m_scene.material.color);
        numberField("specular", m_scene.material.specular);
        numberField("shininess", m_scene.material.shininess);
        m_out += '}';
    }

    const Scene& m_scene;
    std::string m_out;
    std::vector<const Node*> m_starts;
    std::unordered_map<const Node*, std::uint64_t> m_uses;
    std::unordered_map<const Node*, std::string> m_names;
    std::unordered_set<std::string> m_taken;
    std::vector<std::pair<std::string, std::string>> m_aliases;
    std::vector<const Node*> m_order;
    std::uint64_t m_counter = 0;
};

}  // namespace

std::string writeScene(const Scene& scene) { return SceneWriter(scene).write(); }

void saveScene(const Scene& scene, const std::string& path) {
    writeFileAtomically(path, writeScene(scene));
}

}  // namespace blobtree
