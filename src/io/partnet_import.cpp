// `hoifit import-partnet`: a raw PartNet-Mobility folder -> ArticulatedModel (see
// include/hoifit/partnet.hpp for the conventions).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <glm/glm.hpp>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/obj.hpp"
#include "hoifit/partnet.hpp"
#include "io/partnet_contacts.hpp"
#include "io/partnet_mesh.hpp"
#include "io/partnet_urdf.hpp"

namespace hoifit {

namespace fs = std::filesystem;
using partnet::name_text;
using partnet::TriMesh;
using partnet::Urdf;
using partnet::UrdfJointType;
using Warn = std::function<void(const std::string&)>;

namespace {

constexpr float kWeldTolerance = 1e-6f;        // canonical units (largest extent 1)
constexpr float kMaxSimplifyError = 0.05f;     // relative to each part's extent
constexpr size_t kMinPartTriangles = 12;       // a part's share never drops below this
constexpr uint64_t kMaxTextBytes = 64u << 20;  // URDF, semantics and JSON files

// SAPIEN world (z up, front -x) -> canonical (y up, front +z): (x, y, z) -> (-y, z, -x).
// glm is column-major: the columns are the images of the world axes.
const glm::dmat3 kWorldToCanonical(0, 0, -1,  // x -> -z
                                   -1, 0, 0,  // y -> -x
                                   0, 1, 0);  // z -> +y

// A link's visual meshes, in the canonical frame before centring and scaling.
struct LinkGeometry {
  std::vector<glm::dvec3> vertices;
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<std::string> skipped;  // the visuals' meshes left out (missing or empty)
};

// A revolute or prismatic joint whose child is labelled door, drawer or lid.
struct Candidate {
  int joint = -1;  // index into urdf.joints
  int link = -1;   // its child link
  PartnetPartKind kind = PartnetPartKind::Door;
};

struct Box {
  glm::dvec3 lo{std::numeric_limits<double>::infinity()};
  glm::dvec3 hi{-std::numeric_limits<double>::infinity()};
  void add(const glm::dvec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  bool empty() const { return lo.x > hi.x; }
  double diagonal() const { return empty() ? 0.0 : glm::length(hi - lo); }
};

// The label of a link: semantics.txt, else mobility_v2.json; a link without meshes and
// with a single child joint (SAPIEN's "<link>_helper" between a slider and a screw joint)
// takes its child's label.
std::string link_label(const Urdf& urdf, int link,
                       const std::map<std::string, std::string>& semantics,
                       const std::map<std::string, std::string>& mobility) {
  const std::string& name = urdf.links[size_t(link)].name;
  if (const auto it = semantics.find(name); it != semantics.end()) return it->second;
  if (const auto it = mobility.find(name); it != mobility.end()) return it->second;
  const auto& children = urdf.child_joints[size_t(link)];
  if (urdf.links[size_t(link)].visuals.empty() && children.size() == 1)
    return link_label(urdf, urdf.link_index(urdf.joints[size_t(children[0])].child), semantics,
                      mobility);
  return {};
}

// Each link's pose in the URDF world (the root's frame), every joint at position 0.
std::vector<partnet::Pose> world_poses(const Urdf& urdf) {
  std::vector<partnet::Pose> pose(urdf.links.size());
  for (const int link : urdf.topological_order) {
    const int j = urdf.parent_joint[size_t(link)];
    if (j < 0) continue;  // the root: identity
    const partnet::UrdfJoint& joint = urdf.joints[size_t(j)];
    pose[size_t(link)] = pose[size_t(urdf.link_index(joint.parent))].then(joint.origin);
  }
  return pose;
}

// A visual whose mesh file is missing, or has no triangles, is left out with a warning
// (released models have such visuals, and D3D-HOI's processing skips them too); an OBJ that
// does not parse is an error.
LinkGeometry load_link_geometry(const fs::path& src_dir, const std::string& urdf_name,
                                const partnet::UrdfLink& link, const partnet::Pose& pose,
                                const Warn& warn) {
  LinkGeometry geometry;
  for (const partnet::UrdfVisual& visual : link.visuals) {
    const std::string where =
        urdf_name + ":line " + std::to_string(visual.line) + ": link " + name_text(link.name);
    const fs::path path = src_dir / visual.mesh;
    const auto skip = [&](const std::string& why) {
      warn(where + " visual " + quote_excerpt(visual.mesh, 80) + ": " + why + "; left out");
      geometry.skipped.push_back(visual.mesh);
    };
    std::error_code ec;
    if (!fs::exists(path, ec) && !ec) {
      skip("no such file");
      continue;
    }
    ObjMesh mesh;
    try {
      // A vertex appended after the text makes a file without vertices or faces parse (and
      // changes nothing else: faces only use vertices above them); it is dropped again.
      mesh = parse_obj(read_file(path) + "\nv 0 0 0\n", path.string(), {.require_faces = false});
      mesh.positions.pop_back();
    } catch (const Error& e) {
      throw bad_input(where + " visual: " + e.what());
    }
    if (mesh.triangles.empty()) {
      skip(mesh.positions.empty() ? "no vertices" : "no faces");
      continue;
    }
    const auto base = uint32_t(geometry.vertices.size());
    for (const auto& p : mesh.positions) {
      const glm::dvec3 local = visual.origin.apply(visual.scale * glm::dvec3(p[0], p[1], p[2]));
      geometry.vertices.push_back(kWorldToCanonical * pose.apply(local));
    }
    for (const auto& t : mesh.triangles)
      geometry.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  return geometry;
}

// For every link, the candidate whose part it belongs to (-1: the base): its own when it is
// a candidate's child, else its parent link's.
std::vector<int> assign_links(const Urdf& urdf, const std::vector<Candidate>& candidates) {
  std::vector<int> owner(urdf.links.size(), -1);
  for (const int link : urdf.topological_order) {
    const int j = urdf.parent_joint[size_t(link)];
    if (j >= 0) owner[size_t(link)] = owner[size_t(urdf.link_index(urdf.joints[size_t(j)].parent))];
    for (size_t c = 0; c < candidates.size(); ++c)
      if (candidates[c].link == link) owner[size_t(link)] = int(c);
  }
  return owner;
}

// The box of the vertices the triangles of the given links use.
Box part_box(const std::vector<LinkGeometry>& geometry, const std::vector<int>& owner, int part) {
  Box box;
  for (size_t l = 0; l < geometry.size(); ++l) {
    if (owner[l] != part) continue;
    for (const auto& t : geometry[l].triangles)
      for (const uint32_t v : t) box.add(geometry[l].vertices[v]);
  }
  return box;
}

// The box of every vertex a triangle uses.
Box drawn_box(const std::vector<LinkGeometry>& geometry) {
  Box box;
  for (const LinkGeometry& g : geometry)
    for (const auto& t : g.triangles)
      for (const uint32_t v : t) box.add(g.vertices[v]);
  return box;
}

// Removes the candidates with no triangles or smaller than min_size * the model's diagonal
// (their links fall to the part above) and returns them. Folding a part only grows the
// part above it, so judging every candidate on the initial assignment is final.
std::vector<Candidate> drop_tiny_candidates(std::vector<Candidate>& candidates, const Urdf& urdf,
                                            const std::vector<LinkGeometry>& geometry,
                                            double min_size) {
  const double model_diagonal = drawn_box(geometry).diagonal();
  const std::vector<int> owner = assign_links(urdf, candidates);
  std::vector<Candidate> kept, dropped;
  for (size_t c = 0; c < candidates.size(); ++c) {
    const Box box = part_box(geometry, owner, int(c));
    const bool large = !box.empty() && box.diagonal() >= min_size * model_diagonal;
    (large ? kept : dropped).push_back(candidates[c]);
  }
  candidates = std::move(kept);
  return dropped;
}

// The links of one part merged into one mesh, centred and scaled, then welded.
TriMesh part_mesh(const std::vector<LinkGeometry>& geometry, const std::vector<int>& owner,
                  int part, const glm::dvec3& centre, double scale) {
  TriMesh mesh;
  for (size_t l = 0; l < geometry.size(); ++l) {
    if (owner[l] != part) continue;
    const auto base = uint32_t(mesh.vertices.size());
    for (const glm::dvec3& p : geometry[l].vertices) {
      const glm::dvec3 q = scale * (p - centre);
      mesh.vertices.push_back({float(q.x), float(q.y), float(q.z)});
    }
    for (const auto& t : geometry[l].triangles)
      mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  return partnet::weld(mesh, kWeldTolerance);
}

// The rule of write_cad_model: non-empty, no '/', not starting with '.'.
std::string require_plain_name(const std::string& value, const std::string& what) {
  if (value.empty() || value.front() == '.' || value.find('/') != std::string::npos)
    throw bad_input(what + " " + quote_excerpt(value) +
                    " is not a plain folder name (non-empty, no '/', not starting with '.')");
  return value;
}

}  // namespace

std::optional<PartnetPartKind> classify_partnet_label(std::string_view label) {
  bool door = false, drawer = false, lid = false;
  size_t begin = 0;
  while (begin <= label.size()) {
    size_t end = label.find('_', begin);
    if (end == std::string_view::npos) end = label.size();
    const std::string_view word = label.substr(begin, end - begin);
    door = door || word == "door";
    drawer = drawer || word == "drawer";
    lid = lid || word == "lid" || word == "cover" || word == "screen";
    begin = end + 1;
  }
  if (door) return PartnetPartKind::Door;
  if (drawer) return PartnetPartKind::Drawer;
  if (lid) return PartnetPartKind::Lid;
  return std::nullopt;
}

ArticulatedModel import_partnet(const fs::path& src_dir, const PartnetImportOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(src_dir, ec)) throw bad_input(src_dir.string() + ": no such model folder");
  const std::string category = require_plain_name(options.category, "category");
  // The id is the folder's own name, also for "path/to/123/" or "path/to/123/.".
  fs::path folder = fs::absolute(src_dir, ec).lexically_normal();
  if (!folder.has_filename()) folder = folder.parent_path();
  const std::string id = require_plain_name(folder.filename().string(), "model folder name");
  if (!(options.min_part_size >= 0.0 && options.min_part_size < 1.0))
    throw bad_input("min_part_size must lie in [0, 1)");

  const fs::path urdf_path = src_dir / "mobility.urdf";
  const fs::path semantics_path = src_dir / "semantics.txt";
  const fs::path mobility_path = src_dir / "mobility_v2.json";
  const Urdf urdf = partnet::parse_urdf(read_file(urdf_path, kMaxTextBytes), urdf_path.string());
  const std::map<std::string, std::string> semantics =
      partnet::parse_semantics(read_file(semantics_path, kMaxTextBytes), semantics_path.string());
  const std::map<std::string, std::string> mobility =
      partnet::parse_mobility_v2(read_file(mobility_path, kMaxTextBytes), mobility_path.string());
  for (const auto& [link, label] : semantics)
    if (urdf.link_index(link) < 0)
      throw bad_input(semantics_path.string() + ": link " + name_text(link) + " is not in " +
                      urdf_path.filename().string());
  const Warn warn = options.warn ? options.warn : [](const std::string& text) {
    std::fprintf(stderr, "warning: %s\n", text.c_str());
  };
  const auto append = [](std::string& list, const std::string& item) {
    list += (list.empty() ? "" : ", ") + item;
  };

  // Candidate movable parts.
  std::vector<Candidate> candidates;
  std::string other_movables;  // for the error when there is no candidate
  std::string continuous;      // doors, drawers and lids on continuous joints (not imported)
  for (size_t j = 0; j < urdf.joints.size(); ++j) {
    const partnet::UrdfJoint& joint = urdf.joints[j];
    const int child = urdf.link_index(joint.child);
    const std::string label = link_label(urdf, child, semantics, mobility);
    const auto kind = classify_partnet_label(label);
    if (joint.type == UrdfJointType::Continuous) {
      // Below a helper link (no meshes, this joint its only child: the link above carries
      // this label, link_label) on a revolute or prismatic joint, the link moves with that
      // joint, which is imported; below a helper on a fixed joint it is not, and is named.
      const int parent = urdf.link_index(joint.parent);
      const int above = urdf.parent_joint[size_t(parent)];
      const bool below_helper = urdf.links[size_t(parent)].visuals.empty() &&
                                urdf.child_joints[size_t(parent)].size() == 1 && above >= 0 &&
                                (urdf.joints[size_t(above)].type == UrdfJointType::Revolute ||
                                 urdf.joints[size_t(above)].type == UrdfJointType::Prismatic);
      if (kind && !below_helper)
        append(continuous, name_text(joint.child) + " " + name_text(label));
      continue;
    }
    if (joint.type != UrdfJointType::Revolute && joint.type != UrdfJointType::Prismatic) continue;
    if (kind)
      candidates.push_back({int(j), child, *kind});
    else
      append(other_movables, name_text(joint.child) + " " + name_text(label));
  }

  const std::vector<partnet::Pose> pose = world_poses(urdf);
  std::vector<LinkGeometry> geometry;
  for (size_t l = 0; l < urdf.links.size(); ++l)
    geometry.push_back(
        load_link_geometry(src_dir, urdf_path.string(), urdf.links[l], pose[l], warn));
  // A candidate left without triangles because its meshes were left out is an error (a
  // part without meshes of its own in the URDF is folded, below).
  {
    const std::vector<int> owner = assign_links(urdf, candidates);
    for (size_t c = 0; c < candidates.size(); ++c) {
      std::string skipped;
      for (size_t l = 0; l < geometry.size(); ++l)
        if (owner[l] == int(c))
          for (const std::string& mesh : geometry[l].skipped)
            append(skipped, quote_excerpt(mesh, 80));
      if (!skipped.empty() && part_box(geometry, owner, int(c)).empty())
        throw bad_input(src_dir.string() + ": part " +
                        name_text(urdf.links[size_t(candidates[c].link)].name) +
                        " has no triangles: its meshes are missing or empty (" + skipped + ")");
    }
  }

  const std::vector<Candidate> tiny =
      drop_tiny_candidates(candidates, urdf, geometry, options.min_part_size);
  // The axis and limits of the joints that move parts (partnet_urdf.hpp).
  for (const Candidate& c : candidates)
    if (const std::string& problem = urdf.joints[size_t(c.joint)].motion_error; !problem.empty())
      throw bad_input(problem);
  if (candidates.empty()) {
    std::string too_small;
    for (const Candidate& c : tiny) append(too_small, name_text(urdf.links[size_t(c.link)].name));
    throw bad_input(
        src_dir.string() +
        ": no door, drawer or lid to move (too small: " + (too_small.empty() ? "none" : too_small) +
        "; other revolute/prismatic links: " + (other_movables.empty() ? "none" : other_movables) +
        "; on continuous joints, not imported: " + (continuous.empty() ? "none" : continuous) +
        ")");
  }
  if (!continuous.empty())
    warn(src_dir.string() + ": on continuous joints (no limits), not imported, moving with " +
         "the part above: " + continuous);
  std::sort(candidates.begin(), candidates.end(), [&](const Candidate& a, const Candidate& b) {
    return natural_less(urdf.links[size_t(a.link)].name, urdf.links[size_t(b.link)].name);
  });
  const std::vector<int> owner = assign_links(urdf, candidates);

  // Centre and scale from the box of everything drawn.
  const Box model_box = drawn_box(geometry);
  const glm::dvec3 extent = model_box.hi - model_box.lo;
  const double largest = std::max({extent.x, extent.y, extent.z});
  if (model_box.empty() || !(largest > 0.0) || !std::isfinite(largest))
    throw bad_input(src_dir.string() + ": the meshes have no extent");
  const glm::dvec3 centre = 0.5 * (model_box.lo + model_box.hi);
  const double scale = 1.0 / largest;

  // Parts: movable ones in candidate order, then the base (-1).
  std::vector<TriMesh> meshes;
  std::vector<size_t> counts;
  for (size_t part = 0; part <= candidates.size(); ++part) {
    const int p = part == candidates.size() ? -1 : int(part);
    meshes.push_back(part_mesh(geometry, owner, p, centre, scale));
    counts.push_back(meshes.back().triangles.size());
    if (counts.back() == 0) {
      const std::string which =
          p < 0 ? std::string("the base (fixed links)")
                : "part " + name_text(urdf.links[size_t(candidates[part].link)].name);
      throw bad_input(src_dir.string() + ": " + which + " has no triangle of non-zero area");
    }
  }
  const std::vector<size_t> budget =
      partnet::split_triangle_budget(counts, options.target_triangles, kMinPartTriangles);

  ArticulatedModel model;
  model.category = category;
  model.id = id;
  for (size_t part = 0; part < candidates.size(); ++part) {
    TriMesh mesh = partnet::simplify(meshes[part], budget[part], kMaxSimplifyError);
    const Candidate& c = candidates[part];
    const partnet::UrdfJoint& urdf_joint = urdf.joints[size_t(c.joint)];
    // The joint's frame is its child link's frame at position 0: the axis passes through
    // its origin, and <axis> is given in it.
    const partnet::Pose& frame = pose[size_t(c.link)];
    const glm::dvec3 origin = scale * (kWorldToCanonical * frame.t - centre);
    const glm::dvec3 axis = glm::normalize(kWorldToCanonical * (frame.R * urdf_joint.axis));
    const bool prismatic = urdf_joint.type == UrdfJointType::Prismatic;
    Joint joint;
    joint.type = prismatic ? JointType::Prismatic : JointType::Revolute;
    joint.origin = {origin.x, origin.y, origin.z};
    joint.axis = {axis.x, axis.y, axis.z};
    joint.lower = prismatic ? urdf_joint.lower * scale : urdf_joint.lower;
    joint.upper = prismatic ? urdf_joint.upper * scale : urdf_joint.upper;
    const std::vector<uint32_t> contacts = partnet::pick_contacts(mesh.vertices, joint, c.kind);
    const std::vector<uint32_t> merged =
        append_part(model, std::to_string(part) + "_rescaled_sapien", std::move(mesh.vertices),
                    std::move(mesh.triangles), joint);
    for (const uint32_t v : contacts) model.parts.back().contacts.push_back(merged[v]);
  }
  TriMesh base = partnet::simplify(meshes.back(), budget.back(), kMaxSimplifyError);
  append_part(model, std::to_string(candidates.size()) + "_rescaled_sapien",
              std::move(base.vertices), std::move(base.triangles), std::nullopt);
  if (double(model.triangles.size()) > partnet::kFarOverTarget * double(options.target_triangles))
    warn(src_dir.string() + ": simplified to " + std::to_string(model.triangles.size()) +
         " triangles, far over the target of " + std::to_string(options.target_triangles) +
         " (meshes of many separate pieces)");
  validate_model(model, src_dir.string());
  return model;
}

}  // namespace hoifit
