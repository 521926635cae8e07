// The procedural CAD models (synth_cad.hpp): validity, size, canonical frame, closed and
// outward-wound parts, joint limits, contact placement, the arc a door's contacts travel,
// the write -> read round trip, distinct silhouettes within a category, determinism.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "hoifit/cad.hpp"
#include "hoifit/error.hpp"
#include "hoifit/model.hpp"
#include "hoifit/pose.hpp"
#include "hoifit/raster.hpp"
#include "hoifit/synth_cad.hpp"

namespace fs = std::filesystem;

namespace hoifit::test {
namespace {

constexpr double kPi = std::numbers::pi;

// Every category's models, built once for all tests.
const std::map<std::string, std::vector<ArticulatedModel>>& all_models() {
  static const auto models = [] {
    std::map<std::string, std::vector<ArticulatedModel>> m;
    for (const std::string& category : synth_categories()) {
      m[category] = make_category_models(category);
    }
    return m;
  }();
  return models;
}

Vec3d vertex(const ArticulatedModel& model, uint32_t v) {
  const auto& p = model.vertices[v];
  return {p[0], p[1], p[2]};
}

Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec3d& a) { return std::sqrt(dot(a, a)); }

// The distance from p to the joint's axis.
double distance_to_axis(const Joint& joint, const Vec3d& p) {
  const Vec3d d = sub(p, joint.origin);
  const double along = dot(d, joint.axis);
  return std::sqrt(std::max(0.0, dot(d, d) - along * along));
}

// The pose used to look at a model: CAD units as cm (s = 1), no rotation, no translation.
ObjectPose unit_pose(const ArticulatedModel& model) {
  ObjectPose pose;
  pose.theta.assign(model.movable_count(), 0.0);
  return pose;
}

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "hoifit_synthcad_XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

TEST(SynthCad, CategoriesAndIds) {
  EXPECT_EQ(synth_categories(),
            (std::vector<std::string>{"dishwasher", "laptop", "microwave", "refrigerator",
                                      "trashcan", "washingmachine", "oven", "storage_revolute",
                                      "storage_prismatic"}));
  std::set<std::string> ids;
  for (const auto& [category, models] : all_models()) {
    EXPECT_GE(models.size(), 3u) << category;
    for (size_t k = 0; k < models.size(); ++k) {
      const std::string number = (k + 1 < 10 ? "0" : "") + std::to_string(k + 1);
      EXPECT_EQ(models[k].id, "synth_" + category + "_" + number);
      EXPECT_EQ(models[k].category, category);
      EXPECT_TRUE(ids.insert(models[k].id).second);
    }
  }
  try {
    make_category_models("sofa");
    ADD_FAILURE() << "no error for an unknown category";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::BadInput);
    EXPECT_STREQ(e.what(), "unknown synthetic CAD category \"sofa\"");
  }
}

TEST(SynthCad, ModelsAreValidCanonicalAndOfTheRightSize) {
  for (const auto& [category, models] : all_models()) {
    for (const ArticulatedModel& model : models) {
      SCOPED_TRACE(model.id);
      EXPECT_NO_THROW(validate_model(model, model.id));
      EXPECT_GE(model.triangles.size(), 0.9 * kSynthTriangleTarget);
      EXPECT_LE(model.triangles.size(), 1.1 * kSynthTriangleTarget);
      const Aabb box = bounding_box(model);
      float extent = 0;
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(box.min[i] + box.max[i], 0.0f, 1e-5f) << "axis " << i;
        EXPECT_GE(box.min[i], -0.5f - 1e-6f);
        EXPECT_LE(box.max[i], 0.5f + 1e-6f);
        extent = std::max(extent, box.max[i] - box.min[i]);
      }
      EXPECT_NEAR(extent, 1.0f, 1e-5f);
      for (size_t k = 0; k < model.parts.size(); ++k) {
        EXPECT_EQ(model.parts[k].name, std::to_string(k) + "_rescaled_sapien");
      }
    }
  }
}

// Every part is closed and consistently wound: each directed edge a -> b is matched by as
// many b -> a (closed components, whatever is welded between them), and its signed volume is
// positive (outward normals).
TEST(SynthCad, PartsAreClosedAndWoundOutward) {
  for (const auto& [category, models] : all_models()) {
    for (const ArticulatedModel& model : models) {
      for (const Part& part : model.parts) {
        SCOPED_TRACE(model.id + " " + part.name);
        std::map<std::pair<uint32_t, uint32_t>, int> edges;
        double volume = 0;
        for (uint32_t t = part.triangle_begin; t < part.triangle_end; ++t) {
          const auto& tri = model.triangles[t];
          for (int e = 0; e < 3; ++e) ++edges[{tri[e], tri[(e + 1) % 3]}];
          const Vec3d a = vertex(model, tri[0]), b = vertex(model, tri[1]),
                      c = vertex(model, tri[2]);
          volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
                     a[2] * (b[0] * c[1] - b[1] * c[0])) /
                    6;
        }
        int unmatched = 0;
        for (const auto& [edge, count] : edges) {
          const auto reverse = edges.find({edge.second, edge.first});
          if (reverse == edges.end() || reverse->second != count) ++unmatched;
        }
        EXPECT_EQ(unmatched, 0);
        EXPECT_GT(volume, 0.0);
      }
    }
  }
}

TEST(SynthCad, JointsHaveRealisticLimits) {
  for (const auto& [category, models] : all_models()) {
    for (const ArticulatedModel& model : models) {
      ASSERT_GE(model.movable_count(), 1u) << model.id;
      for (size_t k = 0; k < model.movable_count(); ++k) {
        SCOPED_TRACE(model.id + " joint " + std::to_string(k));
        const Joint& joint = model.joints[k];
        EXPECT_EQ(joint.lower, 0.0);
        if (joint.type == JointType::Revolute) {
          // Doors and lids turn about a horizontal or vertical axis, by 85 to 170 degrees.
          EXPECT_NEAR(std::abs(joint.axis[0]) + std::abs(joint.axis[1]), 1.0, 1e-12);
          EXPECT_GE(joint.upper, 85 * kPi / 180);
          EXPECT_LE(joint.upper, 170 * kPi / 180);
          if (category == "laptop") {
            EXPECT_GE(joint.upper, 120 * kPi / 180);
          }
        } else {
          // Drawers slide toward the front by 60-90 % of their depth (full-extension
          // runners: 85 % of the bin, which the front panel and handle make deeper).
          EXPECT_TRUE(category == "storage_prismatic" || category == "refrigerator");
          EXPECT_EQ(joint.axis, (std::array<double, 3>{0, 0, 1}));
          const Aabb box = bounding_box(model, model.parts[k]);
          const double depth = box.max[2] - box.min[2];
          EXPECT_GE(joint.upper, 0.6 * depth);
          EXPECT_LE(joint.upper, 0.9 * depth);
        }
      }
    }
  }
}

// Contacts: 3 to 6 distinct vertices of their own part; on a door or lid, far from the
// hinge (at least 70 % of the part's reach from its axis); on a drawer, at its front.
TEST(SynthCad, ContactsAreWhereAHandGrabs) {
  for (const auto& [category, models] : all_models()) {
    for (const ArticulatedModel& model : models) {
      for (size_t k = 0; k < model.movable_count(); ++k) {
        SCOPED_TRACE(model.id + " part " + std::to_string(k));
        const Part& part = model.parts[k];
        const Joint& joint = model.joints[k];
        EXPECT_GE(part.contacts.size(), 3u);
        EXPECT_LE(part.contacts.size(), 6u);
        EXPECT_TRUE(std::is_sorted(part.contacts.begin(), part.contacts.end()));
        EXPECT_EQ(std::adjacent_find(part.contacts.begin(), part.contacts.end()),
                  part.contacts.end());
        double reach = 0;
        for (uint32_t v = part.vertex_begin; v < part.vertex_end; ++v) {
          reach = std::max(reach, distance_to_axis(joint, vertex(model, v)));
        }
        const Aabb box = bounding_box(model, part);
        for (const uint32_t c : part.contacts) {
          ASSERT_GE(c, part.vertex_begin);
          ASSERT_LT(c, part.vertex_end);
          if (joint.type == JointType::Revolute) {
            EXPECT_GE(distance_to_axis(joint, vertex(model, c)), 0.7 * reach);
          } else {
            EXPECT_GE(model.vertices[c][2], box.max[2] - 1e-6f);
          }
        }
      }
      EXPECT_TRUE(model.base().contacts.empty()) << model.id;
    }
  }
}

// Opening a part by half its range moves its contacts along the expected path: a revolute
// part's by the chord 2 r sin(theta / 2) of their circle about the axis, outward (toward the
// front or up); a drawer's straight forward by theta. The other parts stay where they are.
TEST(SynthCad, OpeningMovesContactsAlongTheArc) {
  for (const auto& [category, models] : all_models()) {
    for (const ArticulatedModel& model : models) {
      const std::vector<float> rest = pose_vertices(model, unit_pose(model));
      for (size_t k = 0; k < model.movable_count(); ++k) {
        SCOPED_TRACE(model.id + " part " + std::to_string(k));
        const Joint& joint = model.joints[k];
        ObjectPose pose = unit_pose(model);
        pose.theta[k] = 0.5 * joint.upper;
        const std::vector<float> open = pose_vertices(model, pose);
        for (const uint32_t c : model.parts[k].contacts) {
          // Back from the camera frame to the CAD frame (y and z negated).
          const Vec3d moved{open[3 * c] - rest[3 * c], -(open[3 * c + 1] - rest[3 * c + 1]),
                            -(open[3 * c + 2] - rest[3 * c + 2])};
          if (joint.type == JointType::Revolute) {
            const double r = distance_to_axis(joint, vertex(model, c));
            EXPECT_NEAR(norm(moved), 2 * r * std::sin(pose.theta[k] / 2), 1e-5);
            EXPECT_GT(std::max(moved[1], moved[2]), 0.3 * norm(moved));
          } else {
            EXPECT_NEAR(moved[0], 0.0, 1e-6);
            EXPECT_NEAR(moved[1], 0.0, 1e-6);
            EXPECT_NEAR(moved[2], pose.theta[k], 1e-5);
          }
        }
        for (size_t j = 0; j < model.parts.size(); ++j) {
          if (j == k) continue;
          const Part& other = model.parts[j];
          EXPECT_TRUE(std::equal(rest.begin() + 3 * other.vertex_begin,
                                 rest.begin() + 3 * other.vertex_end,
                                 open.begin() + 3 * other.vertex_begin));
        }
      }
    }
  }
}

TEST(SynthCad, WriteThenReadGivesTheSameModels) {
  TempDir tmp;
  for (const auto& [category, models] : all_models()) {
    for (const ArticulatedModel& model : models) {
      SCOPED_TRACE(model.id);
      write_cad_model(tmp.path(), model);
      const ArticulatedModel back = read_cad_model(tmp.path(), category, model.id);
      EXPECT_EQ(back.category, model.category);
      EXPECT_EQ(back.id, model.id);
      EXPECT_EQ(back.vertices, model.vertices);
      EXPECT_EQ(back.triangles, model.triangles);
      ASSERT_EQ(back.parts.size(), model.parts.size());
      for (size_t k = 0; k < model.parts.size(); ++k) {
        EXPECT_EQ(back.parts[k].name, model.parts[k].name);
        EXPECT_EQ(back.parts[k].vertex_begin, model.parts[k].vertex_begin);
        EXPECT_EQ(back.parts[k].vertex_end, model.parts[k].vertex_end);
        EXPECT_EQ(back.parts[k].triangle_begin, model.parts[k].triangle_begin);
        EXPECT_EQ(back.parts[k].triangle_end, model.parts[k].triangle_end);
        EXPECT_EQ(back.parts[k].joint, model.parts[k].joint);
        EXPECT_EQ(back.parts[k].contacts, model.parts[k].contacts);
      }
      ASSERT_EQ(back.joints.size(), model.joints.size());
      for (size_t k = 0; k < model.joints.size(); ++k) {
        EXPECT_EQ(back.joints[k].type, model.joints[k].type);
        for (int i = 0; i < 3; ++i) {
          EXPECT_DOUBLE_EQ(back.joints[k].origin[i], model.joints[k].origin[i]);
          EXPECT_NEAR(back.joints[k].axis[i], model.joints[k].axis[i], 1e-15);
        }
        EXPECT_NEAR(back.joints[k].lower, model.joints[k].lower, 1e-14);
        EXPECT_NEAR(back.joints[k].upper, model.joints[k].upper, 1e-14);
      }
    }
    EXPECT_EQ(list_cad_models(tmp.path(), category).size(), models.size());
  }
}

// Seen from the front and a little above, fully opened, the models of a category have
// clearly different silhouettes (hard-mode IoU < 0.95 for every pair).
TEST(SynthCad, ModelsOfACategoryLookDifferent) {
  constexpr uint32_t kSize = 192;
  const Mat3d tilt = rotation_about_axis({1, 0, 0}, 20 * kPi / 180);
  auto rasterizer = make_cpu_rasterizer(2);
  for (const auto& [category, models] : all_models()) {
    SCOPED_TRACE(category);
    auto scene = std::make_shared<RasterScene>();
    scene->width = scene->height = kSize;
    scene->masks.emplace_back(size_t(kSize) * kSize, 0.0f);
    std::vector<RasterItem> items;
    std::vector<float> vertices;
    for (const ArticulatedModel& model : models) {
      scene->models.push_back({uint32_t(model.vertices.size()), model.triangles});
      ObjectPose pose = unit_pose(model);
      pose.r6 = rotation_6d_from_matrix(tilt);
      pose.s = {100, 100, 100};
      pose.x = {0, 0, 400};
      for (size_t k = 0; k < model.movable_count(); ++k) {
        // Prismatic theta is in posed units: scale the limit (model units) by s.
        pose.theta[k] =
            model.joints[k].upper * (model.joints[k].type == JointType::Prismatic ? 100.0 : 1.0);
      }
      RasterItem item;
      item.model = uint32_t(scene->models.size() - 1);
      item.vertex_offset = uint32_t(vertices.size() / 3);
      item.K = {400, 400, 0.5f * kSize, 0.5f * kSize};
      items.push_back(item);
      const std::vector<float> posed = pose_vertices(model, pose);
      vertices.insert(vertices.end(), posed.begin(), posed.end());
    }
    rasterizer->set_scene(scene);
    const HardResult hard = rasterizer->render_hard(items, vertices);
    const size_t pixels = size_t(kSize) * kSize;
    for (size_t a = 0; a < models.size(); ++a) {
      for (size_t b = a + 1; b < models.size(); ++b) {
        size_t both = 0, either = 0;
        for (size_t p = 0; p < pixels; ++p) {
          const bool in_a = hard.coverage[a * pixels + p] != 0;
          const bool in_b = hard.coverage[b * pixels + p] != 0;
          both += in_a && in_b;
          either += in_a || in_b;
        }
        ASSERT_GT(either, 0u);
        EXPECT_LT(double(both) / double(either), 0.95) << models[a].id << " vs " << models[b].id;
      }
    }
  }
}

TEST(SynthCad, Deterministic) {
  for (const std::string category : {"refrigerator", "washingmachine"}) {
    const std::vector<ArticulatedModel> again = make_category_models(category);
    const std::vector<ArticulatedModel>& first = all_models().at(category);
    ASSERT_EQ(again.size(), first.size());
    for (size_t k = 0; k < again.size(); ++k) {
      EXPECT_EQ(again[k].vertices, first[k].vertices);
      EXPECT_EQ(again[k].triangles, first[k].triangles);
      for (size_t j = 0; j < again[k].parts.size(); ++j) {
        EXPECT_EQ(again[k].parts[j].contacts, first[k].parts[j].contacts);
      }
    }
  }
}

}  // namespace
}  // namespace hoifit::test
