/// Scene writing: Tree -> JSON text, iteratively, with shared subtrees as definitions.

#include <blobtree/scene/scene.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <initializer_list>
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

void appendNumbers(std::string& out, const Real* values, std::size_t count) {
    out += '[';
    for (std::size_t i = 0; i < count; ++i) {
        if (i) out += ", ";
        appendNumber(out, values[i]);
    }
    out += ']';
}

void appendVec3(std::string& out, const Vec3& v) { appendNumbers(out, v.data(), 3); }

/// Writes members after the first of an object on one line: ", "KEY": VALUE". As a
/// parameters() visitor it writes a leaf's parameters in the scene format's names and order.
struct ParameterWriter {
    std::string& out;

    void key(const char* name) {
        out += ", \"";
        out += name;
        out += "\": ";
    }
    void point(const char* name, const Vec3& p) {
        key(name);
        appendVec3(out, p);
    }
    void points(const char* name, std::initializer_list<const Vec3*> ps) {
        key(name);
        appendPoints(ps.size(), [&](std::size_t i) -> const Vec3& { return *ps.begin()[i]; });
    }
    void pointList(const char* name, const std::vector<Vec3>& ps, std::size_t /*minCount*/) {
        key(name);
        appendPoints(ps.size(), [&](std::size_t i) -> const Vec3& { return ps[i]; });
    }
    void number(const char* name, Real x) {
        key(name);
        appendNumber(out, x);
    }
    void numbers(const char* name, const Real* first, std::size_t count) {
        key(name);
        appendNumbers(out, first, count);
    }
    void coefficients(const char* name, const Real* first, std::size_t count) {
        numbers(name, first, count);
    }
    /// Terms [c, i, j, k], the powers as integers.
    void terms(const char* name, const std::vector<PolynomialTerm>& ts) {
        key(name);
        out += '[';
        for (std::size_t i = 0; i < ts.size(); ++i) {
            const PolynomialTerm& t = ts[i];
            if (i) out += ", ";
            out += '[';
            appendNumber(out, t.c);
            out += ", " + std::to_string(t.i) + ", " + std::to_string(t.j) + ", " +
                   std::to_string(t.k) + ']';
        }
        out += ']';
    }

  private:
    /// [p0, p1, ...] for the @p count points get(0), get(1), ...
    template <typename Get>
    void appendPoints(std::size_t count, Get get) {
        out += '[';
        for (std::size_t i = 0; i < count; ++i) {
            if (i) out += ", ";
            appendVec3(out, get(i));
        }
        out += ']';
    }
};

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

    void numberField(const char* key, Real v) { ParameterWriter{m_out}.number(key, v); }
    void vec3Field(const char* key, const Vec3& v) { ParameterWriter{m_out}.point(key, v); }

    void writeRef(const Node* n) {
        m_out += "{\"type\": \"ref\", \"name\": ";
        appendString(m_out, m_names.at(n));
        m_out += '}';
    }

    void writeKernelSpec(const KernelSpec& k) {
        m_out += ", \"kernel\": \"";
        m_out += sceneKernelName(k.type);
        m_out += '"';
        if (k.type == KernelType::Poly) {
            m_out += ", \"exponent\": " + std::to_string(k.exponent);
        } else if (k.type == KernelType::Blinn) {
            numberField("blobbiness", k.blobbiness);
        }
    }

    void writeKernel(const Primitive& p) {
        numberField("radius", p.radius);
        numberField("strength", p.strength);
        writeKernelSpec(p.kernel);
    }

    void writePrimitive(const Primitive& p) {
        m_out += "{\"type\": \"";
        m_out += skeletonName(p.skeletonType());
        m_out += '"';
        ParameterWriter fields{m_out};
        std::visit([&](const auto& s) { std::decay_t<decltype(s)>::parameters(s, fields); },
                   p.skeleton);
        writeKernel(p);
        m_out += '}';
    }

    void numberArray(const char* key, const std::vector<Real>& v) {
        m_out += ", \"";
        m_out += key;
        m_out += "\": [";
        for (std::size_t i = 0; i < v.size(); ++i) {
            if (i) m_out += ", ";
            appendNumber(m_out, v[i]);
        }
        m_out += ']';
    }

    /// A particle set: its file (as the scene named it) or its centres as a flat array, then
    /// the arrays it holds inline (the same values whether they came from the file or not).
    void writeParticles(const ParticleSet& ps) {
        const ParticleInput& in = ps.input;
        m_out += "{\"type\": \"particles\"";
        if (!in.file.empty()) {
            m_out += ", \"file\": ";
            appendString(m_out, in.file);
            if (!in.format.empty()) {
                m_out += ", \"format\": ";
                appendString(m_out, in.format);
            }
        } else {
            m_out += ", \"positions\": [";
            for (std::size_t i = 0; i < ps.size(); ++i)
                for (int a = 0; a < 3; ++a) {
                    if (i || a) m_out += ", ";
                    appendNumber(m_out, ps.position(i)[a]);
                }
            m_out += ']';
        }
        if (in.radii) {
            numberArray("radius", *in.radii);
        } else if (in.particleRadius > 0) {
            numberField("particle_radius", in.particleRadius);
            numberField("smoothing_length", in.smoothingLength);
        } else {
            numberField("radius", in.radius);
        }
        if (in.strengths)
            numberArray("strength", *in.strengths);
        else
            numberField("strength", in.strength);
        writeKernelSpec(in.kernel);
        if (in.weights == ParticleWeights::Sph) m_out += ", \"weights\": \"sph\"";
        m_out += '}';
    }

    void writeShape(const ImplicitShape& s) {
        m_out += "{\"type\": \"";
        m_out += shapeName(s.type);
        m_out += '"';
        ParameterWriter fields{m_out};
        ImplicitShape::parameters(s, fields);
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
                if (n.type == NodeType::Particles) {
                    writeParticles(n.particles());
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
