// Contact vertices of movable parts.
#include "io/partnet_contacts.hpp"

#include <algorithm>
#include <cmath>
#include <glm/glm.hpp>
#include <limits>

namespace hoifit::partnet {

namespace {

constexpr size_t kContacts = 5;
constexpr size_t kMinContacts = 3;

glm::dvec3 vec(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }
glm::dvec3 vec(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }

// For each target point, the nearest candidate not taken yet (`distance(candidate, k)` to
// target k); ties go to the candidate listed first.
template <class Distance>
std::vector<uint32_t> nearest_to_targets(const std::vector<uint32_t>& candidates, size_t targets,
                                         Distance distance) {
  std::vector<uint32_t> picked;
  std::vector<bool> taken(candidates.size(), false);
  for (size_t k = 0; k < targets && picked.size() < candidates.size(); ++k) {
    size_t best = 0;
    double best_distance = std::numeric_limits<double>::infinity();
    for (size_t c = 0; c < candidates.size(); ++c) {
      if (taken[c]) continue;
      const double d = distance(candidates[c], k);
      if (d < best_distance) {
        best_distance = d;
        best = c;
      }
    }
    taken[best] = true;
    picked.push_back(candidates[best]);
  }
  return picked;
}

// The candidates with the `count` largest scores (all when fewer), highest first.
std::vector<uint32_t> top_scores(std::vector<uint32_t> candidates, size_t count,
                                 const std::vector<double>& score) {
  std::stable_sort(candidates.begin(), candidates.end(),
                   [&](uint32_t a, uint32_t b) { return score[a] > score[b]; });
  candidates.resize(std::min(count, candidates.size()));
  return candidates;
}

// Vertices whose score lies within `band` of the largest score among `from`.
std::vector<uint32_t> leading_band(const std::vector<uint32_t>& from,
                                   const std::vector<double>& score, double band) {
  double top = -std::numeric_limits<double>::infinity();
  for (const uint32_t i : from) top = std::max(top, score[i]);
  std::vector<uint32_t> out;
  for (const uint32_t i : from)
    if (score[i] >= top - band) out.push_back(i);
  return out;
}

double range_of(const std::vector<uint32_t>& set, const std::vector<double>& value) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const uint32_t i : set) {
    lo = std::min(lo, value[i]);
    hi = std::max(hi, value[i]);
  }
  return set.empty() ? 0.0 : hi - lo;
}

// Ensures at least kMinContacts candidates: when `set` is smaller, the vertices of `wider`
// with the highest scores instead.
std::vector<uint32_t> at_least_min(std::vector<uint32_t> set, const std::vector<uint32_t>& wider,
                                   const std::vector<double>& score) {
  if (set.size() >= kMinContacts) return set;
  return top_scores(wider, kMinContacts, score);
}

// Revolute part: the vertices farthest from the hinge axis (the band within 15% of the
// largest distance), optionally only on the front face (+z, the front quarter of the
// part's depth), spread along the axis around the middle of that edge.
std::vector<uint32_t> far_edge(const std::vector<glm::dvec3>& p, const std::vector<uint32_t>& all,
                               const Joint& joint, bool front_only) {
  const glm::dvec3 o = vec(joint.origin), a = vec(joint.axis);
  std::vector<double> radius(p.size()), along(p.size()), depth(p.size());
  for (const uint32_t i : all) {
    const glm::dvec3 r = p[i] - o;
    along[i] = glm::dot(r, a);
    radius[i] = glm::length(r - along[i] * a);
    depth[i] = p[i].z;
  }
  std::vector<uint32_t> face = all;
  if (front_only)
    face = at_least_min(leading_band(all, depth, 0.25 * range_of(all, depth)), all, depth);
  double far = 0.0;
  for (const uint32_t i : face) far = std::max(far, radius[i]);
  const std::vector<uint32_t> edge =
      at_least_min(leading_band(face, radius, 0.15 * far), face, radius);
  // Targets along the edge: its middle, then +-30% and +-60% of its half length.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const uint32_t i : edge) {
    lo = std::min(lo, along[i]);
    hi = std::max(hi, along[i]);
  }
  const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
  static constexpr double kOffsets[kContacts] = {0.0, -0.3, 0.3, -0.6, 0.6};
  return nearest_to_targets(edge, kContacts, [&](uint32_t i, size_t k) {
    return std::abs(along[i] - (mid + kOffsets[k] * half));
  });
}

// Prismatic part: the front face (the vertices within 10% of the part's depth of the
// leading side when it opens) around the centre of that face.
std::vector<uint32_t> front_centre(const std::vector<glm::dvec3>& p,
                                   const std::vector<uint32_t>& all, const Joint& joint) {
  // The part opens along axis * theta, theta running from lower to upper; the leading side
  // is the one the larger-magnitude limit points to.
  glm::dvec3 d = vec(joint.axis);
  if (std::abs(joint.lower) > std::abs(joint.upper)) d = -d;
  // Two directions across the face.
  const glm::dvec3 helper = std::abs(d.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
  const glm::dvec3 u = glm::normalize(glm::cross(helper, d)), v = glm::cross(d, u);
  std::vector<double> lead(p.size()), pu(p.size()), pv(p.size());
  for (const uint32_t i : all) {
    lead[i] = glm::dot(p[i], d);
    pu[i] = glm::dot(p[i], u);
    pv[i] = glm::dot(p[i], v);
  }
  const std::vector<uint32_t> face =
      at_least_min(leading_band(all, lead, 0.1 * range_of(all, lead)), all, lead);
  double ulo = std::numeric_limits<double>::infinity(), uhi = -ulo, vlo = ulo, vhi = -ulo;
  for (const uint32_t i : face) {
    ulo = std::min(ulo, pu[i]);
    uhi = std::max(uhi, pu[i]);
    vlo = std::min(vlo, pv[i]);
    vhi = std::max(vhi, pv[i]);
  }
  const double uc = 0.5 * (ulo + uhi), vc = 0.5 * (vlo + vhi);
  const double uw = 0.5 * (uhi - ulo), vw = 0.5 * (vhi - vlo);
  // Targets: the centre, then a quarter of the half-widths to either side.
  static constexpr double kOffsets[kContacts][2] = {
      {0, 0}, {-0.25, 0}, {0.25, 0}, {0, -0.25}, {0, 0.25}};
  return nearest_to_targets(face, kContacts, [&](uint32_t i, size_t k) {
    const double du = pu[i] - (uc + kOffsets[k][0] * uw);
    const double dv = pv[i] - (vc + kOffsets[k][1] * vw);
    return du * du + dv * dv;
  });
}

}  // namespace

std::vector<uint32_t> pick_contacts(const std::vector<std::array<float, 3>>& vertices,
                                    const Joint& joint, PartnetPartKind kind) {
  std::vector<glm::dvec3> p(vertices.size());
  std::vector<uint32_t> all(vertices.size());
  for (size_t i = 0; i < vertices.size(); ++i) {
    p[i] = vec(vertices[i]);
    all[i] = uint32_t(i);
  }
  if (all.empty()) return {};
  if (joint.type == JointType::Prismatic) return front_centre(p, all, joint);
  return far_edge(p, all, joint, /*front_only=*/kind == PartnetPartKind::Door);
}

}  // namespace hoifit::partnet
