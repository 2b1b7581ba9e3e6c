// The reports as a user meets them: `envrecon run` and `envrecon report`
// write report.md and report.html with their pictures; Debian's Chromium
// loads the page, every picture in it loads, and a screenshot of it is not
// blank. Every floor is marked met or not, alike in both files.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "recon/base/json_io.h"
#include "recon/io/image_io.h"
#include "tests/support/browser.h"
#include "tests/support/cli.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {
namespace fs = std::filesystem;
using test::RunCli;
using test::TempDir;

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// The page loads in Chromium with every picture, and its screenshot shows them.
void ExpectLoadsInChromium(const fs::path& html, const fs::path& scratch) {
  ASSERT_TRUE(fs::exists(test::kChromium)) << test::kChromium << " is missing: scripts/install-deps installs Debian's chromium";
  const std::string page = ReadWholeFile(html);
  const size_t images = Count(page, "<img ");
  ASSERT_GE(images, 5u) << html;
  const std::string dom = test::LoadedDom(html, scratch / "profile");
  EXPECT_NE(dom.find("data-images=\"" + std::to_string(images) + "/" + std::to_string(images) + "\""), std::string::npos)
      << "not every picture loaded: " << dom.substr(0, std::min<size_t>(dom.size(), 600));
  EXPECT_EQ(dom.find("<p id=\"broken\">"), std::string::npos) << "the page names pictures that did not load";
  const fs::path shot = scratch / "shot.png";
  test::Screenshot(html, shot, scratch / "profile", 1280, 8000);  // tall enough for the pictures below the tables
  ASSERT_TRUE(fs::exists(shot));
  const Image8 img = ReadImage8(shot);
  ASSERT_EQ(img.width, 1280);
  // Not blank: much of it is not white, and the pictures bring many colours
  // (text and tables are grey: a pixel of strong colour is a picture's).
  size_t ink = 0, colourful = 0;
  std::set<uint32_t> colours;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const uint8_t r = img.at(x, y, 0), g = img.at(x, y, 1), b = img.at(x, y, 2);
      ink += r < 240 || g < 240 || b < 240;
      colourful += std::max({r, g, b}) - std::min({r, g, b}) > 60;
      colours.insert((uint32_t(r) << 16) | (uint32_t(g) << 8) | b);
    }
  EXPECT_GT(double(ink) / (double(img.width) * img.height), 0.05);
  EXPECT_GT(double(colourful) / (double(img.width) * img.height), 0.01);
  EXPECT_GT(colours.size(), 500u);
}

// One small experiment (250 tilt steps, textures at 40 texels/m, no
// calibrations): its report, then `envrecon report` of its reconstruction
// with and without the dataset.
TEST(Reports, RunAndReportWriteHtmlReportsWhosePicturesAllLoadInChromium) {
  TempDir tmp;
  const test::CliResult r = RunCli("run -o " + (tmp / "run").string() +
                                   " -q --set tilt.steps=250 --set tilt.step_deg=0.36 --set camera.calibration_views=0 "
                                   "--set laser.range_calibration_distances=0 --set texture.pixels_per_m=40 --set texture.refine_orientations=false");
  ASSERT_EQ(r.code, 0) << r.out;
  const fs::path run = tmp / "run";
  for (const char* f : {"report.md", "report.html", "report/model_s0.png", "report/model_s1.png", "report/model_above.png",
                        "report/cloud_oblique.png", "report/cloud_above.png", "report/contours.png", "report/table_i.png", "report/fig17.png",
                        "report/fig17_views.png"})
    EXPECT_TRUE(fs::exists(run / f)) << f;
  const std::string md = ReadWholeFile(run / "report.md"), html = ReadWholeFile(run / "report.html");
  // Each plane's errors against its true plane, by name.
  EXPECT_NE(md.find("| plane | true plane | returns (true, found, shared) | normal error (deg) | offset error (mm) | dimension error (mm) |"),
            std::string::npos);
  EXPECT_NE(md.find(" | left_wall_0 | "), std::string::npos);
  // Each floor marked in both, alike.
  EXPECT_GE(Count(md, "(met)"), 5u);
  EXPECT_EQ(Count(html, "(met)"), Count(md, "(met)"));
  EXPECT_EQ(Count(html, "NOT MET"), Count(md, "NOT MET"));
  EXPECT_EQ(Count(html, "under the floor"), Count(md, "under the floor"));
  // Fig. 17 measured: frontal to lateral and the stations' own views; the frontal view meets the texture floor.
  const nlohmann::json m = ReadJsonFile(run / "metrics.json");
  ASSERT_TRUE(m.contains("fig17"));
  const auto& views = m["fig17"]["views"];
  ASSERT_EQ(views.size(), 8u);
  EXPECT_EQ(views[0]["view"], "frontal");
  EXPECT_GE(views[0]["psnr_db"].get<double>(), 28.0);
  EXPECT_GE(views[0]["coverage"].get<double>(), 0.9);
  EXPECT_EQ(views[5]["angle_deg"].get<double>(), 75.0);
  // The extinguisher: meshed, textured from the spherical mosaics, its texture's floors met from the
  // stations' photographs, and in the paper's Fig. 17 views the model with it beats the planes-only model.
  for (const char* f : {"report/fig8.png", "report/fig17_objects.png", "report/objects_views.png"})
    EXPECT_TRUE(fs::exists(run / f)) << f;
  ASSERT_TRUE(m["objects"].contains("textures"));
  // (This run is coarse, for speed: 250 tilt steps, no refinement of the
  // photographs' orientations; the floors, PSNR 28 dB and SSIM 0.85, hold
  // even so: 50.7, 50.9 and 54.0 dB when this was written.)
  for (const auto& v : m["objects"]["textures"]) {
    EXPECT_TRUE(v["scored"].get<bool>()) << v.dump();
    EXPECT_GE(v["psnr_db"].get<double>(), 28.0) << v.dump();
    EXPECT_GE(v["ssim"].get<double>(), 0.85) << v.dump();
    EXPECT_GE(v["coverage"].get<double>(), 0.6) << v.dump();
    EXPECT_GT(v["psnr_all_pixels_db"].get<double>(), v["planes_only_psnr_db"].get<double>()) << v.dump();
  }
  ASSERT_EQ(m["objects"]["fig17"].size(), 3u);
  for (const auto& v : m["objects"]["fig17"])
    EXPECT_GT(v["psnr_all_pixels_db"].get<double>(), v["planes_only_psnr_db"].get<double>()) << v.dump();
  EXPECT_NE(md.find("### The paper's Fig. 17 for the extinguisher"), std::string::npos);
  // envrecon evaluate of the same two folders scores the objects' textures
  // as the run's report did: the same views, the same figures within 0.1 dB
  // (the run scales the model's brightness by its textures in memory,
  // evaluate by their files' 8-bit texels), and their means (the sweeps'
  // sphere.objects_texture_psnr_db) from them.
  const test::CliResult ev = RunCli("evaluate " + run.string() + " " + (run / "recon").string() + " -o " + (tmp / "eval").string());
  ASSERT_EQ(ev.code, 0) << ev.out;
  EXPECT_NE(ev.out.find("free-form objects' textures: PSNR"), std::string::npos) << ev.out;
  const nlohmann::json em = ReadJsonFile(tmp / "eval" / "metrics.json");
  ASSERT_TRUE(em.contains("objects") && em["objects"].contains("textures")) << em.dump();
  ASSERT_EQ(em["objects"]["textures"].size(), m["objects"]["textures"].size());
  double mean = 0;
  int covered = 0;
  for (const auto& a : em["objects"]["textures"]) covered += a["scored"].get<bool>();
  ASSERT_GT(covered, 0);
  for (size_t k = 0; k < em["objects"]["textures"].size(); ++k) {
    const auto &a = em["objects"]["textures"][k], &b = m["objects"]["textures"][k];
    EXPECT_EQ(a["object"], b["object"]);
    EXPECT_EQ(a["view"], b["view"]);
    EXPECT_EQ(a["pixels"], b["pixels"]);
    EXPECT_NEAR(a["psnr_db"].get<double>(), b["psnr_db"].get<double>(), 0.1) << a.dump() << " against " << b.dump();
    // The photograph's own agreement with the truth there: the same photograph, from memory or its file.
    if (a["scored"].get<bool>()) {
      ASSERT_TRUE(a.contains("photo_psnr_db") && b.contains("photo_psnr_db")) << a.dump();
      EXPECT_NEAR(a["photo_psnr_db"].get<double>(), b["photo_psnr_db"].get<double>(), 1e-6);
      EXPECT_GT(a["photo_psnr_db"].get<double>(), 30.0) << a.dump();  // a flat red: only the sensor noise
    }
    EXPECT_EQ(a["scored"].get<bool>(), a["scored_pixels"].get<long long>() >= 100) << a.dump();
    if (a["scored"].get<bool>()) mean += a["psnr_db"].get<double>() / covered;
  }
  EXPECT_NEAR(em["sphere"]["objects_texture_psnr_db"].get<double>(), mean, 1e-9);
  EXPECT_EQ(em["sphere"]["objects_texture_views"].get<int>(), covered);
  EXPECT_NEAR(em["sphere"]["objects_texture_psnr_db"].get<double>(), m["sphere"]["objects_texture_psnr_db"].get<double>(), 0.1);
  // ... and the objects' meshes, read back from object_meshes.json on the
  // cloud posed as registration.json says, as the run scored them in memory.
  EXPECT_NE(ev.out.find("free-form objects' meshes:"), std::string::npos) << ev.out;
  ASSERT_TRUE(em["objects"].contains("meshes")) << em.dump();
  ASSERT_EQ(em["objects"]["meshes"].size(), m["objects"]["meshes"].size());
  ASSERT_GE(em["objects"]["meshes"].size(), 2u);  // the extinguisher's body and top
  for (size_t k = 0; k < em["objects"]["meshes"].size(); ++k) {
    const auto &a = em["objects"]["meshes"][k], &b = m["objects"]["meshes"][k];
    EXPECT_EQ(a["name"], b["name"]);
    EXPECT_EQ(a["triangles"], b["triangles"]);
    EXPECT_GT(a["triangles"].get<long long>(), 0) << a.dump();
    for (const char* f : {"f_score_1cm", "f_score_2cm", "accuracy_median_m", "completeness_median_m"})
      EXPECT_NEAR(a[f].get<double>(), b[f].get<double>(), 1e-9) << f << ": " << a.dump() << " against " << b.dump();
  }
  ExpectLoadsInChromium(run / "report.html", tmp / "chromium_run");

  // envrecon report with the dataset: scored, with the stations' views and Fig. 17.
  const test::CliResult with = RunCli("report " + (run / "recon").string() + " " + run.string() + " -o " + (tmp / "scored").string());
  ASSERT_EQ(with.code, 0) << with.out;
  EXPECT_NE(with.out.find("scored against the ground truth"), std::string::npos) << with.out;
  const std::string scored = ReadWholeFile(tmp / "scored" / "report.md");
  EXPECT_NE(scored.find("## Planes against the ground truth"), std::string::npos);
  EXPECT_NE(scored.find("report/fig17.png"), std::string::npos);
  EXPECT_NE(scored.find("report/model_s0.png"), std::string::npos);
  // Without the dataset: no scores, no station views, the planes as found.
  const test::CliResult bare = RunCli("report " + (run / "recon").string() + " -o " + (tmp / "bare").string());
  ASSERT_EQ(bare.code, 0) << bare.out;
  const std::string bare_md = ReadWholeFile(tmp / "bare" / "report.md");
  EXPECT_EQ(bare_md.find("## Planes against the ground truth"), std::string::npos);
  EXPECT_NE(bare_md.find("## Planes\n"), std::string::npos);
  EXPECT_NE(bare_md.find("## Planes: the paper's Table I"), std::string::npos);
  EXPECT_FALSE(fs::exists(tmp / "bare" / "report" / "model_s0.png"));
  EXPECT_TRUE(fs::exists(tmp / "bare" / "report" / "model_above.png"));
  ExpectLoadsInChromium(tmp / "bare" / "report.html", tmp / "chromium_bare");
}

TEST(Reports, AFolderThatIsNoReconstructionIsRefusedNamingTheFileAndNothingIsWritten) {
  TempDir tmp;
  const fs::path empty = tmp / "empty";
  fs::create_directories(empty);
  const test::CliResult r = RunCli("report " + empty.string() + " -o " + (tmp / "none").string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find((empty / "labels.ply").string()), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(tmp / "none" / "report.html"));
}

}  // namespace
}  // namespace envrecon
