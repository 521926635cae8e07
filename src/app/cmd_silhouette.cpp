// `hoifit silhouette`: renders one mesh whose vertices are already in the OpenCV camera
// frame; a debugging tool for users and for us.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "hoifit/backend.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/npy.hpp"
#include "hoifit/obj.hpp"

namespace hoifit::app {

namespace {
const char* kHelp = R"(usage: hoifit silhouette --mesh M.obj --fx F --fy F --cx C --cy C
                         --width W --height H --out DIR [--sigma 1e-4]
                         [--target T.npy] [--loss mask|mse] [--hard]
                         [--backend auto|cpu|vulkan] [--device N]
Writes DIR/silhouette.npy (H x W float32, row 0 at the top); with --target (H x W mask)
also DIR/grad.npy (V x 3 float32, dE/dV) and DIR/energy.json ({"energy": E}), E being the
mask term (0.3/0.6/0.1 form) or with --loss mse the plain mean of (S - M)^2. With --hard,
also DIR/coverage.npy (uint8), DIR/face.npy (int32, -1 none) and DIR/depth.npy (float32).
)";
}  // namespace

int cmd_silhouette(const std::vector<std::string>& argv) {
  Args args(argv,
            {"mesh", "fx", "fy", "cx", "cy", "width", "height", "sigma", "target", "loss",
             "backend", "device", "out"},
            {"help", "hard"});
  if (args.has("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  const std::filesystem::path mesh_path = args.required("mesh");
  const std::filesystem::path out_dir = args.required("out");
  const double fx = args.number("fx", 0, 1e-6, 1e9);
  const double fy = args.number("fy", 0, 1e-6, 1e9);
  if (!args.has("fx") || !args.has("fy")) throw bad_input("missing required option --fx/--fy");
  const double cx = args.number("cx", 0, -1e9, 1e9);
  const double cy = args.number("cy", 0, -1e9, 1e9);
  const long width = args.integer("width", 0, 1, 16384);
  const long height = args.integer("height", 0, 1, 16384);
  if (!args.has("width") || !args.has("height"))
    throw bad_input("missing required option --width/--height");
  if (!args.has("cx") || !args.has("cy")) throw bad_input("missing required option --cx/--cy");
  RasterOptions options;
  options.sigma = float(args.number("sigma", 1e-4, 1e-12, 1e3));
  const bool mse = args.choice("loss", {"mask", "mse"}) == 1;

  const ObjMesh mesh = read_obj(mesh_path);
  auto scene = std::make_shared<RasterScene>();
  scene->width = uint32_t(width);
  scene->height = uint32_t(height);
  RasterModel model;
  model.vertex_count = uint32_t(mesh.positions.size());
  model.triangles = mesh.triangles;
  scene->models.push_back(model);
  const bool has_target = args.has("target");
  if (has_target) {
    const std::string target = args.str("target", "");
    NpyArray arr = read_npy(target);
    expect_shape(arr, {height, width}, target);
    require_finite(arr, target);
    scene->masks.push_back(arr.as<float>());
    options.loss = mse ? LossKind::Mse : LossKind::Mask;
  } else {
    options.loss = LossKind::None;
    options.gradients = false;
  }
  options.silhouette = true;

  std::vector<float> vertices;
  for (const auto& p : mesh.positions) vertices.insert(vertices.end(), p.begin(), p.end());
  RasterItem item;
  item.K = {float(fx), float(fy), float(cx), float(cy)};
  auto renderer =
      make_rasterizer(args.str("backend", "auto"), int(args.integer("device", -1, -1, 1 << 20)));
  renderer->set_scene(scene);
  const RasterResult r = renderer->render({item}, vertices, options);
  HardResult hard;
  if (args.has("hard")) hard = renderer->render_hard({item}, vertices);

  std::filesystem::create_directories(out_dir);
  const std::vector<size_t> image{size_t(height), size_t(width)};
  write_npy(out_dir / "silhouette.npy", image, r.silhouette.data());
  if (has_target) {
    write_npy(out_dir / "grad.npy", {mesh.positions.size(), 3}, r.grad.data());
    write_json_atomic(out_dir / "energy.json", nlohmann::json{{"energy", r.energy[0]}});
  }
  if (args.has("hard")) {
    write_npy(out_dir / "coverage.npy", image, hard.coverage.data());
    write_npy(out_dir / "face.npy", image, hard.face.data());
    write_npy(out_dir / "depth.npy", image, hard.depth.data());
  }
  std::printf("%s: %ux%u, %zu faces%s\n", renderer->name().c_str(), scene->width, scene->height,
              mesh.triangles.size(),
              has_target ? (", energy " + std::to_string(r.energy[0])).c_str() : "");
  return 0;
}

}  // namespace hoifit::app
