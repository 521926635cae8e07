// hoifit: synthetic D3D-HOI videos (issue 4 §3, "Scenes and output").
//
// A scene is one procedural CAD model (synth_cad.hpp), one movable part, one hand and one
// contact vertex, seen by a 1280x720 pinhole camera (focal 1000-1500 px, principal point at
// the centre). The object stands 150-300 cm away (its centre's depth), turned within +-60
// degrees of facing the camera, pitch 0.05-0.25 rad (seen from slightly above), roll within
// +-0.05 rad, scaled per axis to 0.9-1.1 times the real size its model was designed as
// (synth_model_size_cm; fridges at most 175 cm tall). Its part, of the joint type its
// category is scored in (sliding for storage_prismatic, hinged elsewhere), moves: still,
// opening (revolute 40-100 degrees, prismatic 20-40 cm, within the limits and, for a
// drawer, within the fit's range term's 100 x its model-unit limit in cm), sometimes partly
// closing, still.
//
// A Mannequin (synth_person.hpp) stands in front of the object's front face, faces it, and
// keeps its palm on the posed contact vertex (plus the d3d offset) while the part moves
// (the interaction frames); before and after, its arms hang relaxed. Its feet stay planted
// on one spot for the whole video: the spot is searched on a grid in front of and beside
// the closed part's handle so that, crouching and leaning as the mannequin does, the palm
// follows the contact over the whole opening, the body (balls at its joints) keeps out of
// every part's box (the moving one moved) and of the table, and the facing normal
// (REFERENCE.md §2) stays within 28 degrees of the heading. The opening drawn in the range
// is mapped into [the range's least, the largest opening the palm follows from one spot],
// further capped, where that still reaches the least, at what it follows without crouching
// much deeper than it did to grab the closed part (handles that sink, on bottom-hinged
// doors, are followed down); the spot with the shallowest crouch, nearest to standing in
// front of the handle, is taken. Both hands are planned, with the drawn contact or the
// part's next one the palm can follow; the more comfortable plan decides the hand. The
// person's floor is perpendicular to the object's up and lies at its bottom (laptops and
// microwaves stand on a 75 / 90 cm table above it, drawn in the frames).
//
// The camera is then drawn (orientation, focal length, depth, the object's image position)
// until the whole object, on every frame, lies inside the frame with a 24 px margin, and the
// person's head, shoulders, arms and pelvis inside it too; among such draws, one where the
// person's trunk covers less than 40 % of the object's image box. Tall objects take many
// draws (later draws take wider views, down to 1000 px); when no draw fits the person, the
// object alone, the person as near to the frame as that allows. So the placements are not
// uniform over the ranges above: the selection favours the far and wide end (in a review's
// 36 scenes of seed 11, half the objects at 290 cm or more, half the focal lengths under
// 1050 px, 21 of 36 yaws beyond 40 degrees; every fridge at 300 cm and 1000 px).
//
// Everything is in the OpenCV camera frame in cm (pose.hpp). The object's pose is
// V = R Psi(s ⊙ F v) + x with R = Rx(pitch) Ry(yaw) Rz(roll) (REFERENCE.md §2).
//
// Output (write_synth_video), the D3D-HOI layout that load_video reads (REFERENCE.md §1):
//   3d_info.txt               14 lines: 3 headers, pitch, yaw, roll (rad), translation x, y,
//                             z (m), dimensions x y z (cm), CAD id, part id, fx, fy
//   jointstate.txt            per frame: degrees (revolute) or cm (prismatic)
//   frames/NNNN.jpg           a shaded render of object, person and table (flat colours,
//                             Lambert)
//   gt_mask/NNNN_object_mask.npy  uint8 256x256 hard silhouette of the object in the frame
//                             padded to a 1280 square (rows at offset 280), 1/5 scale;
//                             d3d: boundary pixels flipped at random (mask_flip_probability)
//   smplv2d/NNNN.npy          V x 2 float32: the person's vertices projected, full-res pixels
//   smplmesh/NNNN.obj         the person in reference units (to_reference_units)
//   joints3d/NNNN.npy         49 x 3 float32 in the same units; a frame without a detected
//                             person (d3d preset, occasionally) gets 147 values, shape (147,)
//                             (the person is still drawn in its frame and in smplv2d/smplmesh)
//   body.json                 Mannequin::body_json at the assumed height, 175 cm (the
//                             reference's for EFT meshes), whatever height the person was
//                             drawn at: estimated meshes do not know the person's size
// The scene's numbers are rounded as 3d_info.txt and jointstate.txt store them (9 and 6
// decimals) when it is drawn, so the masks and frames agree exactly with those files.
//
// The CAD ids of 3d_info.txt are unsigned integers, so write_synth_dataset writes the
// models under numeric ids: synth_cad_numeric_id (1000 * (category index + 1) + model
// number, e.g. the first dishwasher is "1001").
//
// Determinism: a scene is a pure function of (category, video index, options); all random
// numbers come from a splitmix64 stream seeded with (seed, category, video index), and the
// files are written in a fixed order, so the same seed gives the same bytes.
#pragma once
#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hoifit/model.hpp"
#include "hoifit/pose.hpp"
#include "hoifit/primitives.hpp"
#include "hoifit/synth_person.hpp"

namespace hoifit {

enum class SynthPreset {
  Clean,  // no noise: palm on the contact vertex, person 175 cm, exact 2D vertices
  D3d,    // like estimated inputs: 2D noise ~3 px, palm 3-8 cm off, height 155-190 cm,
          // facing jitter ~10 degrees, an occasional frame without a detected person
};

struct SynthOptions {
  SynthPreset preset = SynthPreset::D3d;
  std::vector<std::string> categories;  // empty: all nine
  uint32_t videos = 1;                  // per category
  uint32_t frames = 0;                  // per video; 0: random in 20..40; else at least 2
  uint64_t seed = 1;
  // Force the model (index into make_category_models) and its moving part instead of
  // drawing them (the draws still happen, so the rest of the scene is drawn as before);
  // out of range: Error (BadInput).
  std::optional<uint32_t> model_index, part;
  // Set (by a signal handler): write_synth_dataset throws interrupted_error() before its
  // next model or video; what it wrote before stays, each video folder whole.
  const std::atomic<bool>* stop = nullptr;
  // write_synth_dataset into a folder whose synth.json records other content options:
  // false, an error; true, its videos/ and cad/ are removed first (only with a synth.json,
  // the proof that they are a synthetic dataset's).
  bool replace = false;
  unsigned threads = 0;  // the host threads that render the masks and frames (0: all)
};

// Image geometry shared by every synthetic video.
inline constexpr int kSynthWidth = 1280, kSynthHeight = 720;
inline constexpr int kSynthMaskSize = 256;  // 1280 / 5
// The height body.json states (see the layout above).
inline constexpr double kAssumedPersonHeightCm = 175.0;

struct SynthScene {
  std::string category;
  std::string video_name;  // "<prefix>-NNNN", e.g. "b005-0001"
  uint32_t model_index = 0;  // into make_category_models(category)
  uint32_t part = 0;         // the moving part (index of its joint)
  Hand hand = Hand::Right;
  uint32_t contact_vertex = 0;  // merged vertex index on that part

  double focal = 1000;  // fx = fy, full-resolution pixels; cx, cy = image centre
  double pitch = 0, yaw = 0, roll = 0;  // radians
  ObjectPose pose;                      // r6, x (cm), s; theta all 0 (the rest pose)
  std::array<double, 3> dimensions_cm{};  // the scaled model's box, s ⊙ extent
  double table_cm = 0;  // the object stands this far above the person's floor

  std::vector<double> motion;    // per frame, radians (revolute) or cm (prismatic)
  std::vector<bool> interacting;  // per frame: the hand holds the contact vertex

  double height_cm = 175;
  // The object frame: the camera frame before R and x (y down, the object's front facing
  // -z, centred like the model), where the person is planned.
  std::array<double, 3> palm_offset_cm{};  // palm target minus contact vertex (d3d), object frame
  double facing_jitter = 0;                // radians added to the person's heading (+z)
  // Per frame: the floor point midway between the person's ankles, object frame. The same
  // on every frame: the feet stay planted.
  std::vector<std::array<double, 3>> stance_cm;
  std::vector<bool> detected;              // per frame: joints3d holds the 49 joints
  double vertex_noise_px = 0;              // sigma of the 2D vertex noise (d3d: 3 px)
  // Probability that a gt_mask pixel on the silhouette's boundary (a 4-neighbour differs)
  // is flipped: about a pixel of boundary noise (d3d: 0.3).
  double mask_flip_probability = 0;
  uint64_t noise_seed = 0;                 // for the 2D vertex noise
};

// The video name prefix of a category (REFERENCE.md §1), e.g. "b005" for refrigerator.
std::string_view synth_video_prefix(std::string_view category);
// The numeric CAD id a synthetic model is written under (see above).
std::string synth_cad_numeric_id(std::string_view category, uint32_t model_index);

// Draws scene `video_index` (0-based) of a category. `models` is
// make_category_models(category). Throws Error (BadInput) for an unknown category.
SynthScene make_synth_scene(const std::vector<ArticulatedModel>& models,
                            std::string_view category, uint32_t video_index,
                            const SynthOptions& options);

// The object pose of frame t (the rest pose with the part moved by motion[t]).
ObjectPose synth_object_pose(const ArticulatedModel& model, const SynthScene& scene,
                             std::size_t frame);
// The person's pose at frame t, in the camera frame (cm).
PersonPose synth_person_pose(const ArticulatedModel& model, const SynthScene& scene,
                             std::size_t frame);
// The table a laptop or microwave stands on (table_cm > 0; empty otherwise), in the camera
// frame: a top under the object, 20 cm wider on either side, its front edge 8 cm in front
// of the object's, on four legs down to the person's floor. Drawn in frames/*.jpg only.
SimpleMesh synth_table_mesh(const ArticulatedModel& model, const SynthScene& scene);

// Writes one video folder whole (a temporary folder that replaces dir; nothing of an
// earlier video in dir is left, and on failure dir is left as it was).
// threads: the renderers' host threads (0: all).
void write_synth_video(const std::filesystem::path& dir, const ArticulatedModel& model,
                       const SynthScene& scene, const Mannequin& mannequin, unsigned threads = 0);

// Writes out/videos/<category>/<video>/ for options.videos videos of each category and
// out/cad/<category>/<numeric id>/ for every model of those categories, and first
// out/synth.json: the options that decide each video's content (synth_manifest_json). A
// folder that holds one of the same content may be written again, with other categories
// or more videos (a video's bytes depend only on those options, its category and its
// index); one with other content, or with videos and no synth.json, is Error (BadInput)
// naming the difference, unless options.replace (above). Returns the videos written.
std::size_t write_synth_dataset(const std::filesystem::path& out, const SynthOptions& options);

// synth.json: {"generator": "hoifit synth", "hoifit_version", "preset": "clean" | "d3d",
// "seed", "frames" (null: drawn per video), "model_index", "part" (null: drawn)}.
std::string synth_manifest_json(const SynthOptions& options);

}  // namespace hoifit
