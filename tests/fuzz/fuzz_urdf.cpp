// libFuzzer entry point for the raw PartNet-Mobility readers (src/io/partnet_urdf.hpp):
// mobility.urdf, and on the same input its companions semantics.txt and mobility_v2.json.
// Any input must either parse into a consistent kinematic tree (one root, every link after
// its parent, unit axes, finite ordered limits, finite poses, relative mesh paths) or throw
// a clean hoifit::Error (fuzz_check.hpp); any other exception, crash or sanitizer report is
// a bug. Built and run by ctest when clang's libFuzzer is available (CMakeLists.txt,
// HOIFIT_FUZZ); all targets: scripts/fuzz.sh.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "hoifit/error.hpp"
#include "io/partnet_urdf.hpp"

namespace {

namespace pn = hoifit::partnet;

void require(bool ok) {
  if (!ok) std::abort();
}

bool finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

bool finite(const pn::Pose& p) {
  return finite(p.R[0]) && finite(p.R[1]) && finite(p.R[2]) && finite(p.t);
}

void check_urdf(const pn::Urdf& u) {
  const std::size_t n = u.links.size();
  require(n > 0 && u.root >= 0 && std::size_t(u.root) < n);
  require(u.parent_joint.size() == n && u.child_joints.size() == n);
  require(u.topological_order.size() == n && u.parent_joint[std::size_t(u.root)] == -1);
  std::vector<int> position(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const int l = u.topological_order[i];
    require(l >= 0 && std::size_t(l) < n && position[std::size_t(l)] < 0);
    position[std::size_t(l)] = int(i);
  }
  for (std::size_t l = 0; l < n; ++l) {
    require(!u.links[l].name.empty());
    for (const pn::UrdfVisual& v : u.links[l].visuals)
      require(!v.mesh.empty() && v.mesh.front() != '/' && finite(v.origin) && finite(v.scale));
    if (int(l) == u.root) continue;
    const int j = u.parent_joint[l];
    require(j >= 0 && std::size_t(j) < u.joints.size());
    const int parent = u.link_index(u.joints[std::size_t(j)].parent);
    require(parent >= 0 && position[std::size_t(parent)] < position[l]);
  }
  for (const pn::UrdfJoint& j : u.joints) {
    require(!j.name.empty() && finite(j.origin) && finite(j.axis));
    require(std::abs(glm::length(j.axis) - 1.0) < 1e-9);
    require(std::isfinite(j.lower) && std::isfinite(j.upper) && j.lower <= j.upper);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string urdf_name = "fuzz/mobility.urdf";
  try {
    check_urdf(pn::parse_urdf(text, urdf_name));
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, urdf_name);
  }
  const std::string semantics_name = "fuzz/semantics.txt";
  try {
    for (const auto& [link, label] : pn::parse_semantics(text, semantics_name)) {
      require(!link.empty() && !label.empty());
      require(link.find_first_of(" \t\n") == std::string::npos);
      require(label.find_first_of(" \t\n") == std::string::npos);
    }
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, semantics_name);
  }
  const std::string mobility_name = "fuzz/mobility_v2.json";
  try {
    for (const auto& [link, part] : pn::parse_mobility_v2(text, mobility_name)) {
      require(link.rfind("link_", 0) == 0 && link.size() > 5);
      (void)part;
    }
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, mobility_name);
  }
  return 0;
}
