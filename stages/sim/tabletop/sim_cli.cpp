// sgflow sim: the simulated worlds from the command line (installed as sgflow-sim; `sgflow sim ...` runs it).
//   render    write PNG views of a scene (RGB, colorized depth, 16-bit depth, instance masks, boxes) + truth.json
//   check     validate scene files (every problem as FILE:LINE:COL)
//   generate  write a seeded random configuration of a scene as a new scene file
//   act       execute actions in a scene and render the result
//   bench     RGB-D views per second at a resolution, on one core
#include "world.hpp"

#include <sgflow/exit_codes.hpp>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <regex>

namespace fs = std::filesystem;
using namespace sgflow::tabletop;

namespace {

struct RenderArgs {
  int views = 0;
  int width = 640;
  int height = 480;
  double hfov = 60.0;
  bool single_view = false;
  std::uint64_t seed = 1;
  bool randomize = false;
  double rgb_noise = 0.0;
  double depth_noise = 0.0;
  bool no_shadows = false;
  std::string profile = "clean";
};

void add_render_options(CLI::App* app, RenderArgs& a) {
  app->add_option("--views", a.views, "Views in the sweep (default: the scene's camera.views)")->check(CLI::Range(0, 360));
  app->add_option("--width", a.width, "Image width")->capture_default_str()->check(CLI::Range(16, 4096));
  app->add_option("--height", a.height, "Image height")->capture_default_str()->check(CLI::Range(16, 4096));
  app->add_option("--hfov", a.hfov, "Horizontal field of view, degrees")->capture_default_str()->check(CLI::Range(10.0, 150.0));
  app->add_flag("--single-view", a.single_view, "The harsh setting: the scene's fixed camera, with its occluders");
  app->add_option("--seed", a.seed, "Seed of the noise, the random configuration and the failure injection")->capture_default_str();
  app->add_flag("--randomize", a.randomize, "Start from a seeded random configuration");
  app->add_option("--rgb-noise", a.rgb_noise, "RGB noise (8-bit levels, standard deviation)")->check(CLI::Range(0.0, 64.0));
  app->add_option("--depth-noise", a.depth_noise, "Depth noise at 1 m (metres, standard deviation)")->check(CLI::Range(0.0, 0.1));
  app->add_flag("--no-shadows", a.no_shadows, "No shadow rays");
  app->add_option("--profile", a.profile, "Sensing profile: clean or realistic (stages/sim/README.md)")
      ->capture_default_str()
      ->check(CLI::IsMember(sensing_profile_names()));
}

WorldOptions options_of(const RenderArgs& a) {
  WorldOptions o;
  o.views = a.views;
  o.width = a.width;
  o.height = a.height;
  o.hfov_deg = a.hfov;
  o.single_view = a.single_view;
  o.seed = a.seed;
  o.randomize = a.randomize;
  o.rgb_noise = static_cast<float>(a.rgb_noise);
  o.depth_noise = static_cast<float>(a.depth_noise);
  o.shadows = !a.no_shadows;
  o.profile = a.profile;
  return o;
}

cv::Vec3b instance_color(int id) {
  if (id == 0) return {0, 0, 0};
  const double h = std::fmod(id * 0.618033988749895, 1.0) * 180.0;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(h, 200, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  return bgr.at<cv::Vec3b>(0, 0);
}

nlohmann::json truth_json(const TabletopWorld& w) {
  nlohmann::json j;
  j["scene"] = w.scene().file;
  j["step"] = w.step();
  for (const auto& o : w.objects()) {
    j["objects"].push_back({{"name", o.name},
                            {"class", o.label},
                            {"position", {o.position.x(), o.position.y(), o.position.z()}},
                            {"yaw_deg", o.yaw * 180.0 / std::numbers::pi},
                            {"size", {o.size.x(), o.size.y(), o.size.z()}}});
    if (o.info().shape == Shape::kMicrowave) j["objects"].back()["door"] = o.door_open() ? "open" : "closed";
  }
  j["relations"] = nlohmann::json::array();
  for (const auto& r : w.truth()) j["relations"].push_back({r.subject, r.relation, r.object});
  return j;
}

int write_views(TabletopWorld& world, const fs::path& out, const std::string& prefix) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    std::fprintf(stderr, "sgflow sim: cannot create %s: %s\n", out.c_str(), ec.message().c_str());
    return 1;
  }
  nlohmann::json truth = truth_json(world);
  const auto views = world.capture();
  for (std::size_t v = 0; v < views.size(); ++v) {
    const auto& img = views[v].image;
    char stem[64];
    std::snprintf(stem, sizeof stem, "%sview_%02zu", prefix.c_str(), v);
    cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<std::uint8_t*>(img.rgb.data())), bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    cv::Mat depth(img.height, img.width, CV_32F, const_cast<float*>(img.depth.data()));
    cv::Mat mm;
    depth.convertTo(mm, CV_16U, 1000.0);
    double lo = 0, hi = 0;
    cv::minMaxLoc(depth, &lo, &hi, nullptr, nullptr, depth > 0);
    cv::Mat scaled, colored;
    depth.convertTo(scaled, CV_8U, hi > lo ? -255.0 / (hi - lo) : 0.0, hi > lo ? 255.0 * hi / (hi - lo) : 0.0);
    cv::applyColorMap(scaled, colored, cv::COLORMAP_TURBO);
    colored.setTo(cv::Scalar(0, 0, 0), depth == 0);
    cv::Mat mask(img.height, img.width, CV_8UC3);
    cv::Mat boxes = bgr.clone();
    nlohmann::json jview;
    jview["camera_in_base"] = {{"position", {views[v].camera.pose.translation().x(), views[v].camera.pose.translation().y(),
                                             views[v].camera.pose.translation().z()}}};
    jview["intrinsics"] = {{"fx", views[v].camera.fx}, {"fy", views[v].camera.fy}, {"cx", views[v].camera.cx}, {"cy", views[v].camera.cy}};
    for (int y = 0; y < img.height; ++y) {
      for (int x = 0; x < img.width; ++x) mask.at<cv::Vec3b>(y, x) = instance_color(img.mask[static_cast<std::size_t>(y) * img.width + x]);
    }
    for (std::size_t i = 0; i < img.boxes.size(); ++i) {
      const auto& b = img.boxes[i];
      if (b.pixels == 0) continue;
      const cv::Vec3b c = instance_color(static_cast<int>(i + 1));
      cv::rectangle(boxes, {b.x0, b.y0}, {b.x1, b.y1}, cv::Scalar(c[0], c[1], c[2]), 2);
      cv::putText(boxes, world.objects()[i].name, {b.x0, std::max(12, b.y0 - 4)}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(c[0], c[1], c[2]), 1);
      jview["boxes"].push_back({{"name", world.objects()[i].name}, {"x", b.x0}, {"y", b.y0}, {"width", b.x1 - b.x0 + 1},
                                {"height", b.y1 - b.y0 + 1}, {"pixels", b.pixels}});
    }
    const fs::path base = out / stem;
    bool ok = cv::imwrite(base.string() + "_rgb.png", bgr) && cv::imwrite(base.string() + "_depth.png", colored) &&
              cv::imwrite(base.string() + "_depth16.png", mm) && cv::imwrite(base.string() + "_mask.png", mask) &&
              cv::imwrite(base.string() + "_boxes.png", boxes);
    if (!ok) {
      std::fprintf(stderr, "sgflow sim: cannot write %s_*.png\n", base.c_str());
      return 1;
    }
    truth["views"].push_back(jview);
  }
  std::ofstream(out / (prefix + "truth.json")) << truth.dump(2) << "\n";
  std::printf("wrote %zu views (rgb, depth, depth16 in mm, mask, boxes) and %struth.json to %s\n", views.size(), prefix.c_str(), out.c_str());
  return 0;
}

std::optional<Scene> load(const std::string& file) {
  try {
    return load_scene(file);
  } catch (const SceneError& e) {
    for (const auto& p : e.problems()) std::fprintf(stderr, "%s\n", p.c_str());
    return std::nullopt;
  }
}

// "pick_and_place(kiwi_1, bowl_1)" or "pick_and_place kiwi_1 bowl_1"
bool parse_action(const std::string& text, std::string& name, std::vector<std::string>& args) {
  static const std::regex call(R"(^\s*([a-z_]+)\s*\(([^)]*)\)\s*$)");
  std::smatch m;
  std::string rest;
  if (std::regex_match(text, m, call)) {
    name = m[1];
    rest = m[2];
    std::replace(rest.begin(), rest.end(), ',', ' ');
  } else {
    std::istringstream in(text);
    in >> name;
    std::getline(in, rest);
  }
  std::istringstream in(rest);
  std::string a;
  while (in >> a) {
    a.erase(std::remove(a.begin(), a.end(), '"'), a.end());
    args.push_back(a);
  }
  return !name.empty();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sgflow sim: the simulated worlds (tabletop) from the command line: render views a person can look at, check and "
               "generate scene files, execute actions, measure rendering speed."};
  app.name("sgflow sim");
  app.require_subcommand(1);

  std::string scene_file, out_dir;
  RenderArgs ra;
  auto* render = app.add_subcommand("render", "Render a scene's views as PNG files (RGB, colorized depth, 16-bit depth in mm, masks, boxes) and truth.json");
  render->add_option("scene", scene_file, "Scene file (YAML)")->required();
  render->add_option("--out,-o", out_dir, "Output directory")->required();
  add_render_options(render, ra);

  std::vector<std::string> files;
  auto* check = app.add_subcommand("check", "Validate scene files: exit 0 when valid, else every problem as FILE:LINE:COL");
  check->add_option("scenes", files, "Scene files")->required();

  std::string output;
  auto* generate = app.add_subcommand("generate", "Write a seeded random configuration of a scene as a new scene file");
  generate->add_option("scene", scene_file, "Scene file (YAML)")->required();
  generate->add_option("--seed", ra.seed, "Seed")->capture_default_str();
  generate->add_option("--output,-o", output, "Write here (default: stdout)");

  std::vector<std::string> actions;
  double p_miss = 0, p_drop = 0, p_misplace = 0, p_blocked = 0;
  auto* act = app.add_subcommand("act", "Execute actions in a scene, print each result, then render the final state");
  act->add_option("scene", scene_file, "Scene file (YAML)")->required();
  act->add_option("actions", actions, "Actions: 'open(microwave_1)' 'pick_and_place(kiwi_1, microwave_1)' ...")->required();
  act->add_option("--out,-o", out_dir, "Render the views after every action into this directory");
  act->add_option("--p-grasp-miss", p_miss, "Failure injection: grasp miss probability")->check(CLI::Range(0.0, 1.0));
  act->add_option("--p-drop", p_drop, "Failure injection: drop probability")->check(CLI::Range(0.0, 1.0));
  act->add_option("--p-misplace", p_misplace, "Failure injection: misplacement probability")->check(CLI::Range(0.0, 1.0));
  act->add_option("--p-blocked", p_blocked, "Failure injection: blocked probability")->check(CLI::Range(0.0, 1.0));
  add_render_options(act, ra);

  int repeat = 60;
  auto* bench = app.add_subcommand("bench", "Rendering speed: RGB-D views per second on one core (packet queries), with and without shadows and noise");
  bench->add_option("scene", scene_file, "Scene file (YAML)")->required();
  bench->add_option("--repeat", repeat, "Views to render per configuration")->capture_default_str()->check(CLI::Range(1, 100000));
  add_render_options(bench, ra);

  auto* palette_cmd = app.add_subcommand("palette", "Write the detector palette of the tabletop catalog (every class a detector reports, "
                                                    "with its albedo colours and size) as YAML");
  palette_cmd->add_option("--output,-o", output, "Write here (default: stdout)");

  sgflow::state_exit_codes(app);
  if (sgflow::unknown_command(app, argc, argv, "sgflow sim")) return sgflow::exit_code::kUsage;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return sgflow::usage_exit(app, e);
  }

  if (*palette_cmd) {
    std::string text = "# The classes of the tabletop world for detector.segment: albedo colours (linear 0..1) and full extents\n"
                       "# x, y, z in metres. Generated from the object catalog by `sgflow sim palette`.\nclasses:\n";
    char line[512];
    auto colour = [&](const Eigen::Vector3f& c) {
      std::snprintf(line, sizeof line, "[%.3f, %.3f, %.3f]", static_cast<double>(c.x()), static_cast<double>(c.y()), static_cast<double>(c.z()));
      return std::string(line);
    };
    auto entry = [&](const std::string& name, const std::vector<Eigen::Vector3f>& colours, const std::string& mix, const Kind& k) {
      std::string cs;
      for (const auto& c : colours) cs += (cs.empty() ? "" : ", ") + colour(c);
      const char* top = k.shape == Shape::kSphere || k.shape == Shape::kEllipsoid ? "round"
                        : k.shape == Shape::kBox || k.shape == Shape::kCylinder || k.shape == Shape::kMicrowave ? "flat" : "any";
      std::string part_list;
      for (const Part& p : parts()) {
        if (p.kind != k.name) continue;
        std::snprintf(line, sizeof line, "%s{name: %s, size: [%.3f, %.3f, %.3f], state: %s}", part_list.empty() ? "" : ", ", p.name.c_str(), p.size.x(),
                      p.size.y(), p.size.z(), p.state.c_str());
        part_list += line;
      }
      // A container's interior from its cavity (scene.cpp): its floor's height (sgg2d's interior check,
      // stages/sgg2d/interior.hpp).
      std::string interior;
      if (k.container) {
        std::snprintf(line, sizeof line, ", interior: {floor: %.3f}", cavity(make_object(k.name, "")).first.z());
        interior = line;
      }
      std::snprintf(line, sizeof line, "  - {name: %s, colors: [%s], %ssize: [%.3f, %.3f, %.3f], top: %s%s%s}\n", name.c_str(), cs.c_str(),
                    mix.empty() ? "" : ("mix: [" + mix + "], ").c_str(), k.size.x(), k.size.y(), k.size.z(), top,
                    part_list.empty() ? "" : (", parts: [" + part_list + "]").c_str(), interior.c_str());
      text += line;
    };
    for (const Kind& k : catalog()) {
      if (k.colored) {
        for (const auto& [cname, c] : palette()) entry(cname + "_" + k.name, {c}, "", k);
        continue;
      }
      std::vector<Eigen::Vector3f> colours{k.color};
      std::string mix;
      if (k.color2 != Eigen::Vector3f::Zero()) {
        colours.push_back(k.color2);
        // The expected share of each colour on the surface (see world::shade_albedo).
        if (k.pattern == static_cast<int>(sgflow::world::Material::Pattern::kSpeckle)) mix = "0.875, 0.125";
        else if (k.pattern == static_cast<int>(sgflow::world::Material::Pattern::kStripes)) mix = "0.5, 0.5";
      }
      if (k.shape == Shape::kMicrowave) colours.push_back({0.25F, 0.25F, 0.28F});  // the control panel
      entry(k.name, colours, mix, k);
    }
    if (output.empty()) std::fputs(text.c_str(), stdout);
    else std::ofstream(output) << text;
    return 0;
  }

  if (*check) {
    int bad = 0;
    for (const auto& f : files) {
      if (load(f)) std::printf("%s: ok\n", f.c_str());
      else ++bad;
    }
    return bad == 0 ? 0 : 1;
  }
  auto scene = load(scene_file);
  if (!scene) return 1;
  if (ra.single_view && scene->single_view.line == 0) {
    std::fprintf(stderr, "%s: --single-view: the scene has no single_view: section\n", scene_file.c_str());
    return 1;
  }
  try {
    if (*render) {
      TabletopWorld world(*scene, options_of(ra));
      return write_views(world, out_dir, "");
    }
    if (*generate) {
      const auto objects = random_configuration(*scene, ra.seed);
      YAML::Node root = YAML::LoadFile(scene_file);
      YAML::Node list(YAML::NodeType::Sequence);
      for (const auto& o : objects) {
        YAML::Node n;
        n["name"] = o.name;
        n["class"] = o.kind;
        if (!o.color.empty()) n["color"] = o.color;
        n["at"].push_back(std::round(o.position.x() * 1e4) / 1e4);
        n["at"].push_back(std::round(o.position.y() * 1e4) / 1e4);
        n["at"].push_back(std::round(o.position.z() * 1e4) / 1e4);
        n["at"].SetStyle(YAML::EmitterStyle::Flow);
        n["yaw_deg"] = std::round(o.yaw * 180.0 / std::numbers::pi * 10) / 10;
        if (o.info().shape == Shape::kMicrowave) n["door"] = o.door_open() ? "open" : "closed";
        n.SetStyle(YAML::EmitterStyle::Flow);
        list.push_back(n);
      }
      root["objects"] = list;
      YAML::Emitter e;
      e << root;
      const std::string text = std::string("# Generated by `sgflow sim generate ") + scene_file + " --seed " + std::to_string(ra.seed) + "`\n" + e.c_str() + "\n";
      if (output.empty()) std::fputs(text.c_str(), stdout);
      else std::ofstream(output) << text;
      return 0;
    }
    if (*act) {
      WorldOptions o = options_of(ra);
      o.failures = {p_miss, p_drop, p_misplace, p_blocked};
      TabletopWorld world(*scene, o);
      int failures = 0;
      for (std::size_t i = 0; i < actions.size(); ++i) {
        std::string name;
        std::vector<std::string> args;
        parse_action(actions[i], name, args);
        const auto r = world.execute(name, args);
        std::printf("%s -> %s%s%s%s\n", actions[i].c_str(), r.outcome.c_str(), r.error.empty() ? "" : ": ", r.error.c_str(),
                    r.injected.empty() ? "" : (" [injected " + r.injected + "]").c_str());
        failures += r.success ? 0 : 1;
        if (!out_dir.empty()) {
          if (int rc = write_views(world, out_dir, "step_" + std::to_string(world.step()) + "_"); rc != 0) return rc;
        }
      }
      for (const auto& r : world.truth()) std::printf("  %s %s %s\n", r.subject.c_str(), r.relation.c_str(), r.object.c_str());
      return failures == 0 ? 0 : 1;
    }
    if (*bench) {
      std::printf("scene %s, %dx%d, %d views per configuration, one core (Embree threads=1)\n", scene_file.c_str(), ra.width, ra.height, repeat);
      struct Config {
        const char* name;
        bool shadows;
        bool masks;
        float rgb, depth;
      };
      for (const Config& c : {Config{"shaded + shadows + masks", true, true, 0, 0}, Config{"shaded, no shadows", false, false, 0, 0},
                              Config{"shadows + masks + noise", true, true, 3.0F, 0.002F}}) {
        WorldOptions o = options_of(ra);
        o.shadows = c.shadows;
        o.masks = c.masks;
        o.rgb_noise = c.rgb;
        o.depth_noise = c.depth;
        TabletopWorld world(*scene, o);
        const auto cams = world.cameras();
        (void)world.render_view(cams[0], 0);  // builds the BVH
        const auto t0 = std::chrono::steady_clock::now();
        std::size_t pixels = 0;
        for (int i = 0; i < repeat; ++i) pixels += world.render_view(cams[static_cast<std::size_t>(i) % cams.size()], i).image.depth.size();
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf("  %-26s %8.1f views/s  %6.2f ms/view  %6.1f Mrays/s primary\n", c.name, repeat / s, 1e3 * s / repeat, pixels / s / 1e6);
      }
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow sim: %s\n", e.what());
    return 1;
  }
  return 0;
}
