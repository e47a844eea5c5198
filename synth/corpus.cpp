#include "synth/corpus.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/fnv1a.h"
#include "keypose/data/seed_mix.h"
#include "keypose/data/split.h"
#include "keypose/data/tod_io.h"
#include "synth/scene.h"
#include "synth/texture.h"

namespace kp::synth {

namespace fs = std::filesystem;

namespace {

using V3 = Eigen::Vector3d;

// An independent seed for every (corpus seed, what, i, j, k).
std::uint64_t seed_of(std::initializer_list<std::uint64_t> v) {
  std::uint64_t h = 0x6b657970;
  for (std::uint64_t x : v) h = mix64(h ^ x);
  return h | 1;  // never 0 (0 means "use the scan seed" for textures)
}
std::uint64_t name_code(const std::string& s) { return fnv1a(s); }

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// The families a corpus draws its board textures from ("noise" is kept for tables).
const std::vector<std::string>& board_families() {
  static const std::vector<std::string> f{"pebbles", "wood", "fabric", "checker", "stripes", "blobs"};
  return f;
}

struct TextureSpec {
  std::string name;  // a family or an image file
  std::uint64_t seed = 0;
  MatTone tone;
};

// A faded or dark mat (`faded_mats` of the procedural ones): the pattern kept at 10-60 % of its
// contrast over a flat colour from near black to pale, as cloths and worn prints show theirs.
MatTone draw_tone(std::uint64_t seed, double faded_share) {
  std::mt19937_64 rng(seed);
  MatTone t;
  if (uniform(rng, 0, 1) >= faded_share) return t;
  t.contrast = uniform(rng, 0.1, 0.6);
  const double grey = uniform(rng, 25, 200);
  t.level = {std::min(255.0, grey * uniform(rng, 0.85, 1.15)), grey, std::min(255.0, grey * uniform(rng, 0.85, 1.15))};
  return t;
}

std::vector<TextureSpec> corpus_textures(const CorpusOptions& o) {
  std::vector<TextureSpec> t;
  const auto& fam = board_families();
  for (int j = 0; j < o.textures; ++j) {
    // Cycle through the families in a seeded order so a few textures already span several.
    const std::uint64_t s = seed_of({o.seed, 0x7e47, static_cast<std::uint64_t>(j)});
    t.push_back({fam[(static_cast<std::size_t>(j) + o.seed) % fam.size()], s,
                 draw_tone(seed_of({o.seed, 0x70e5, static_cast<std::uint64_t>(j)}), o.faded_mats)});
  }
  for (const auto& img : o.texture_images) t.push_back({img, 1, {}});  // the user's mats, as they are
  return t;
}

// The glass of an instance: index of refraction and a faint tint.
void instance_glass(const std::string& object, int index, std::uint64_t seed, double max_haze, SceneLook& look) {
  std::mt19937_64 rng(seed_of({seed, 0x91a5, name_code(object), static_cast<std::uint64_t>(index)}));
  look.ior = uniform(rng, 1.44, 1.6);
  const double strength = uniform(rng, 0.2, 1.6);
  look.absorption = V3(uniform(rng, 0.3, 2.0), uniform(rng, 0.3, 2.0), uniform(rng, 0.3, 2.0)) * strength;
  look.haze = max_haze * uniform(rng, 0.0, 1.0);  // clean glass to a worn bottle that shows pale on a dark mat
}

// Everything a real capture varies from session to session.
void draw_look(std::mt19937_64& rng, int max_distractors, SceneLook& look) {
  const double el = uniform(rng, 35, 80) * M_PI / 180, az = uniform(rng, 0, 2 * M_PI);
  look.light = V3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  look.ambient = uniform(rng, 0.45, 0.72);
  look.light_strength = uniform(rng, 0.2, 0.55);
  look.exposure = uniform(rng, 0.78, 1.2);
  look.wall_tint = V3(uniform(rng, 0.8, 1.1), uniform(rng, 0.8, 1.1), uniform(rng, 0.8, 1.1));
  static const char* tables[] = {"noise", "fabric", "wood", "blobs"};
  look.table_texture = tables[std::uniform_int_distribution<int>(0, 3)(rng)];
  look.table_contrast = uniform(rng, 0.05, 0.45);
  look.table_level = uniform(rng, 90, 200);
  look.lens_blur = uniform(rng, 0.35, 1.0);
  look.distractors = std::uniform_int_distribution<int>(0, std::max(0, max_distractors))(rng);
}

// The capture booth (`--scene booth`), drawn after the rest of the look so that room corpora stay
// as they were. Wide ranges: the real sample's booth (walls a hand behind the board, one lamp
// glaring on the right wall) is one draw among many.
void draw_booth(std::mt19937_64& rng, const Board& board, SceneLook& look) {
  const double hx = board.size.x() / 2, hy = board.size.y() / 2;
  Room& room = look.room;
  room.wall_back = hy + uniform(rng, 0.02, 0.5);
  room.wall_x = hx + uniform(rng, 0.05, 0.7);
  room.wall_front = -hy - uniform(rng, 0.8, 1.6);
  room.table = {-hx - uniform(rng, 0.0, 0.4), -hy - uniform(rng, 0.0, 0.35), hx + uniform(rng, 0.0, 0.4),
                room.wall_back};
  room.floor_depth = uniform(rng, 0.6, 0.9);
  room.floor_level = uniform(rng, 15, 90);
  const int lamps = std::uniform_int_distribution<int>(0, 2)(rng);
  for (int i = 0; i < lamps; ++i) {
    Lamp l;
    l.wall = static_cast<Lamp::Wall>(std::uniform_int_distribution<int>(0, 2)(rng));
    l.along = l.wall == Lamp::Wall::back ? uniform(rng, -hx - 0.3, hx + 0.3) : uniform(rng, -hy - 0.4, room.wall_back);
    l.height = uniform(rng, 0.1, 0.8);
    l.radius = uniform(rng, 0.06, 0.3);
    l.strength = uniform(rng, 60, 400);
    room.lamps.push_back(l);
  }
  look.white_balance = V3(uniform(rng, 0.85, 1.15), 1, uniform(rng, 0.85, 1.15));
  look.vignette = uniform(rng, 0, 0.4);
  look.dark_noise = uniform(rng, 0, 6);
}

std::string texture_dir(int j, int k) { return "texture_" + std::to_string(j) + "_pose_" + std::to_string(k); }

nlohmann::json options_json(const CorpusOptions& o) {
  const auto& c = o.camera;
  nlohmann::json j = {{"format", "keypose-corpus"},
                      {"version", 1},
                      {"objects", o.objects},
                      {"instances", o.instances},
                      {"textures", o.textures},
                      {"texture_images", o.texture_images},
                      {"poses", o.poses},
                      {"frames", o.frames},
                      {"test_textures", o.test_textures},
                      {"val_textures", o.val_textures},
                      {"heldout_instances", o.heldout_instances},
                      {"max_distractors", o.max_distractors},
                      {"seed", o.seed},
                      {"camera", {c.fx, c.fy, c.cx, c.cy, c.baseline, c.resx, c.resy}}};
  // Named only when not what corpora made before the option were, so that those continue.
  if (o.camera_paths != kDefaultCameraPaths) j["camera_paths"] = o.camera_paths;
  if (o.scene != kEarlierScene) j["scene"] = o.scene;  // earlier corpora are room corpora
  if (o.max_haze > 0) j["max_haze"] = o.max_haze;
  if (o.faded_mats > 0) j["faded_mats"] = o.faded_mats;
  return j;
}

void validate(const CorpusOptions& o) {
  KP_REQUIRE(!o.out.empty(), "synth corpus: no output folder");
  KP_REQUIRE(!o.objects.empty(), "synth corpus: no objects");
  for (const auto& name : o.objects) object_kind(name);  // throws listing the known ones
  camera_paths(o.camera_paths, o.frames);                // throws naming the known ones
  const auto& scenes = scene_names();
  KP_REQUIRE(std::find(scenes.begin(), scenes.end(), o.scene) != scenes.end(), "synth corpus: scene '", o.scene,
             "' unknown: use booth or room");
  KP_REQUIRE(o.instances >= 1 && o.instances <= 100, "synth corpus: instances ", o.instances, " must be 1..100");
  KP_REQUIRE(o.heldout_instances >= 0 && o.heldout_instances < o.instances, "synth corpus: held-out instances ",
             o.heldout_instances, " must leave at least one of the ", o.instances, " instances for training");
  const int textures = o.textures + static_cast<int>(o.texture_images.size());
  KP_REQUIRE(o.textures >= 0 && textures >= 1 && textures <= 1000, "synth corpus: ", textures,
             " textures; need 1..1000");
  KP_REQUIRE(o.test_textures >= 0 && o.val_textures >= 0 && o.test_textures + o.val_textures < textures,
             "synth corpus: ", o.test_textures, " test and ", o.val_textures, " validation textures leave none of the ",
             textures, " for training");
  KP_REQUIRE(o.max_haze >= 0 && o.max_haze <= 1, "synth corpus: max haze ", o.max_haze, " must be 0..1");
  KP_REQUIRE(o.faded_mats >= 0 && o.faded_mats <= 1, "synth corpus: faded mats ", o.faded_mats,
             " must be a share, 0..1");
  KP_REQUIRE(o.poses >= 1 && o.poses <= 20, "synth corpus: poses ", o.poses, " must be 1..20");
  KP_REQUIRE(o.frames >= 2 && o.frames <= 10000, "synth corpus: frames ", o.frames, " must be 2..10000");
  KP_REQUIRE(o.object_free_frames >= 0 && o.object_free_frames <= o.frames, "synth corpus: object-free frames ",
             o.object_free_frames, " must be 0..", o.frames, " (the frames of a scan)");
  KP_REQUIRE(o.hard_negative_frames >= 0 && o.hard_negative_frames <= o.frames, "synth corpus: hard-negative frames ",
             o.hard_negative_frames, " must be 0..", o.frames, " (the frames of a scan)");
  for (const auto& img : o.texture_images)
    KP_REQUIRE(fs::is_regular_file(img), "synth corpus: texture image ", img, " does not exist");
}

}  // namespace

const std::vector<std::string>& scene_names() {
  static const std::vector<std::string> names{"booth", "room"};
  return names;
}

ObjectParams instance_params(const std::string& object, int index, std::uint64_t seed) {
  const Shape base(object_kind(object), {});
  std::mt19937_64 rng(seed_of({seed, 0x5a9e, name_code(object), static_cast<std::uint64_t>(index)}));
  ObjectParams p;
  p.radius = base.params().radius * uniform(rng, 0.78, 1.25);
  p.height = base.params().height * uniform(rng, 0.8, 1.3);
  p.wall = base.params().wall * uniform(rng, 0.8, 1.25);
  return p;
}

CorpusResult make_corpus(const CorpusOptions& o) {
  validate(o);
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path manifest = o.out / "corpus.json";
  const nlohmann::json want = options_json(o);
  if (fs::exists(manifest) && !o.overwrite) {
    std::ifstream in(manifest);
    nlohmann::json have;
    try {
      have = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception&) {
      throw Error(detail::concat(manifest.string(), ": unreadable; pass --overwrite to start the corpus again"));
    }
    KP_REQUIRE(have == want, o.out.string(), " holds a corpus made with other options (", manifest.string(),
               "); continue it with the same options, choose another --out, or pass --overwrite");
  } else {
    KP_REQUIRE(o.overwrite || !fs::exists(o.out) || fs::is_empty(o.out), "synth corpus: ", o.out.string(),
               " exists, is not empty and holds no corpus.json; choose another --out or pass --overwrite");
    if (o.overwrite) fs::remove_all(o.out);
    fs::create_directories(o.out);
    write_atomically(manifest, [&](std::ostream& s) { s << want.dump(2) << "\n"; });
  }

  const std::vector<TextureSpec> textures = corpus_textures(o);
  const int T = static_cast<int>(textures.size());
  // Which textures are held out: a seeded shuffle, test first, then validation.
  std::vector<int> order(static_cast<std::size_t>(T));
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 split_rng(seed_of({o.seed, 0x5b17}));
  std::shuffle(order.begin(), order.end(), split_rng);
  tod::Split split;
  for (int n = 0; n < T; ++n)
    split.textures[n < o.test_textures                    ? "test"
                   : n < o.test_textures + o.val_textures ? "val"
                                                          : "train"]
        .push_back(order[static_cast<std::size_t>(n)]);
  for (auto& [name, ids] : split.textures) std::sort(ids.begin(), ids.end());
  auto texture_set = [&](int j) {
    for (const auto& [name, ids] : split.textures)
      if (std::find(ids.begin(), ids.end(), j) != ids.end()) return name;
    return std::string("train");
  };

  fs::create_directories(o.out / "textures");
  fs::create_directories(o.out / "objects");
  const Board board = default_board();
  const auto& region = board.texture_region;
  const int tw = static_cast<int>(std::lround((region[2] - region[0]) / 0.0005)),
            th = static_cast<int>(std::lround((region[3] - region[1]) / 0.0005));
  for (int j = 0; j < T; ++j) {
    const fs::path png = o.out / "textures" / ("texture_" + std::to_string(j) + ".png");
    const TextureSpec& t = textures[static_cast<std::size_t>(j)];
    if (!fs::exists(png)) tod::write_image(png, make_texture(t.name, tw, th, t.seed, t.tone));
  }

  struct Job {
    ScanOptions scan;
    std::string rel, set;
  };
  std::vector<Job> jobs;
  for (const auto& object : o.objects)
    for (int i = 0; i < o.instances; ++i) {
      const std::string instance = object + "_" + std::to_string(i);
      const bool heldout = i >= o.instances - o.heldout_instances;
      split.instances[heldout ? "heldout" : "train"].push_back(instance);
      const ObjectParams params = instance_params(object, i, o.seed);
      const fs::path cad = o.out / "objects" / (instance + ".obj");
      if (!fs::exists(cad))
        write_cad(cad, Shape(object_kind(object), params), 1000, seed_of({o.seed, 0xcad, name_code(instance)}));
      for (int j = 0; j < T; ++j)
        for (int k = 0; k < o.poses; ++k) {
          Job job;
          ScanOptions& s = job.scan;
          s.object = object;
          s.params = params;
          const TextureSpec& t = textures[static_cast<std::size_t>(j)];
          s.texture = t.name;
          s.texture_seed = t.seed;
          s.look.mat = t.tone;
          s.seed = seed_of(
              {o.seed, 0x5ca7, name_code(instance), static_cast<std::uint64_t>(j), static_cast<std::uint64_t>(k)});
          s.camera = o.camera;
          s.board = board;
          s.trajectory = camera_paths(o.camera_paths, o.frames);
          std::mt19937_64 rng(s.seed);
          draw_look(rng, o.max_distractors, s.look);
          instance_glass(object, i, o.seed, o.max_haze, s.look);
          s.noise = uniform(rng, 1.0, 4.0);
          if (o.scene == "booth") draw_booth(rng, board, s.look);
          s.click_views = 0;
          s.require_tags = false;  // training scans; a short path may see fewer than 3 tags
          s.depth = false;
          s.threads = o.threads;
          job.rel = instance + "/" + texture_dir(j, k);
          s.out = o.out / job.rel;
          const std::string tset = texture_set(j);
          job.set = heldout ? (tset == "val" ? "" : "test_instance")
                            : (tset == "train" ? "train"
                               : tset == "val" ? "val"
                                               : "test_texture");
          if (job.set == "test_texture" || job.set == "test_instance") s.object_free_frames = o.object_free_frames;
          if (job.set == "train") s.object_free_frames = o.hard_negative_frames;
          s.registered_depth = o.registered_depth;
          jobs.push_back(std::move(job));
        }
    }

  CorpusResult r;
  const int total = static_cast<int>(jobs.size()) * o.frames;
  int done = 0;
  for (const Job& job : jobs) {
    if (!job.set.empty()) split.sets[job.set].push_back(job.rel);
    ++r.scans;
    r.frames += o.frames;
    if (fs::exists(job.scan.out / "data_params.pbtxt")) {  // finished by an earlier run
      r.object_free += add_object_free_frames(job.scan);
      r.depth_frames += add_registered_depth(job.scan);
      ++r.reused;
      done += o.frames;
      if (o.progress) o.progress(done, total, job.rel);
      continue;
    }
    ScanOptions s = job.scan;
    s.overwrite = fs::exists(s.out);  // a scan folder without data_params.pbtxt is a leftover; a .partial continues
    if (o.progress) s.progress = [&](int d, int) { o.progress(done + d, total, job.rel); };
    make_scan(s);
    if (s.object_free_frames > 0) r.object_free += std::min(s.object_free_frames, o.frames);
    if (s.registered_depth) r.depth_frames += o.frames;
    done += o.frames;
    ++r.rendered;
  }
  split.protocol =
      detail::concat("instance level: test_texture holds the training instances on ", split.textures["test"].size(),
                     " board texture(s) no training scan shows; category level: test_instance holds ",
                     split.instances["heldout"].size(),
                     " instance(s) no training scan shows (on every texture but the "
                     "validation ones); val: the training instances on ",
                     split.textures["val"].size(), " other unseen texture(s), for choosing a checkpoint");
  r.split = o.out / "split.json";
  tod::write_split(r.split, split);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace kp::synth
