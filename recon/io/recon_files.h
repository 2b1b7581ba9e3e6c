// The reconstruction's output folder, written and read here only:
//
//   labels.ply          every point with its plane (-1 discarded), binary PLY
//   planes.json         planes (Hessian normal form), their region polygons, textures
//   objects.json        the free-form objects: returns, centroid, bounds, mesh counts; the spherical mosaics
//   object_meshes.json  the objects' meshes with their texture coordinates (as in the models)
//   stats.json          the paper's Table I and the time of each step
//   model.wrl           VRML 2.0 (the paper's), model.obj + model.mtl, model.glb
//   textures/plane_K.png  each textured plane's texture (RGBA, alpha the mask)
//   textures/sphere_S_NAME.png  station S's spherical mosaic (equirectangular, RGBA)
//   views.json          the photographs' poses, as given and as refined (with a camera)
//   registration.json   the stations' poses, as given and as registered (when registered)
//
// The readers check what they read and raise InputError naming the file and
// the field (JsonIn's paths) for anything malformed or inconsistent.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "recon/geometry/plane.h"
#include "recon/geometry/regions.h"
#include "recon/geometry/segment.h"
#include "recon/pipeline.h"
#include "recon/io/vrml.h"
#include "recon/texture/texture.h"

namespace envrecon {

// A folder a command may write into: new, empty, or one envrecon wrote
// before (it holds a run.json), whose parts of ours are then removed so
// nothing stale stays beside new results. InputError for anything else, so
// no one's files are lost.
void PrepareOutputDir(const std::filesystem::path& dir);
// PrepareOutputDir's refusals without its changes: a command checks its
// folder first, does its work, and clears the folder only when it has
// results to write.
void CheckOutputDir(const std::filesystem::path& dir);

// Writes every file of `r` into `dir` (which must exist), the files over
// `threads` threads (0: every core; the same bytes with any number);
// stats.json, last, holds the time it took (times_s.write), which is also
// returned.
double WriteReconstruction(const Reconstruction& r, const std::filesystem::path& dir, int threads = 0);

// The free-form objects' meshes for the models: one part per object and
// station, textured by that station's spherical mosaic where it has one.
std::vector<ModelObject> ObjectModels(const Reconstruction& r);
// object_meshes.json: those meshes, each part's vertices, triangles, the
// corners' texture coordinates and its mosaic's file (flat arrays).
nlohmann::json ObjectMeshesJson(const std::vector<ModelObject>& objects);
std::vector<ModelObject> ParseObjectMeshesJson(const std::string& text, const std::string& file);
// The file of r.spheres[k] in the folder (textures/sphere_S_NAME.png).
std::string SphereTextureFile(const Reconstruction& r, size_t k);

// The paper's Table I as stats.json (and metrics.json) give it: the counts
// of each stage, the discarded points also as fractions.
nlohmann::json TableIToJson(const SegmentStats& stats);

// planes.json's texture entry: where texel (0, 0) and its axes lie.
struct TextureRecord {
  std::string file;  // relative to the folder
  Eigen::Vector3d origin = Eigen::Vector3d::Zero(), u = Eigen::Vector3d::UnitX(), v = Eigen::Vector3d::UnitY();
  double pixels_per_m = 0;
  int width = 0, height = 0;
  long long texels_seen = 0;
  double offset_m = 0;  // photometric_offset_m
};

// A plane of planes.json.
struct PlaneRecord {
  Plane plane;  // normal, d, centroid, point count, rms
  double area_m2 = 0, edge_limit_m = 0;
  std::vector<PlaneRegion> regions;  // outer and holes, area (no mesh)
  std::optional<TextureRecord> texture;
};

// stats.json.
struct StatsRecord {
  SegmentStats table_i;                 // the counts (the stage times are in times_s)
  std::map<std::string, double> times_s;
  // With textures: the views, their gains and the overlapping pairs.
  int texture_views = 0;
  std::vector<double> gains;
  long long overlap_pairs = 0;
  bool textured = false;
};

// views.json.
struct ViewsRecord {
  int pairs_tried = 0, pairs_used = 0, views_refined = 0;
  double residual_rms_rad = 0;
  std::vector<std::string> refused;
  std::vector<ViewPose> views;          // start, used (refined), correction
};

// The parsers of the JSON files (also the fuzz targets' entries); `file`
// names the file in messages.
std::vector<PlaneRecord> ParsePlanesJson(const std::string& text, const std::string& file);
StatsRecord ParseStatsJson(const std::string& text, const std::string& file);
ViewsRecord ParseViewsJson(const std::string& text, const std::string& file);
std::vector<StationPose> ParseRegistrationJson(const std::string& text, const std::string& file);

// What a reconstruction folder holds, read back.
struct ReconFolder {
  std::filesystem::path dir;
  std::vector<Eigen::Vector3d> points;  // labels.ply, in the input's order
  std::vector<int32_t> labels;          // per point: plane id, -1 discarded
  std::vector<PlaneRecord> planes;
  StatsRecord stats;
  std::optional<ViewsRecord> views;     // views.json, where written
  std::vector<StationPose> stations;    // registration.json, where written (empty otherwise)
  std::vector<ModelObject> objects;     // object_meshes.json, where written: the free-form objects' meshes
  std::vector<Plane> Planes() const;
};

// Reads labels.ply, planes.json and stats.json (each required), views.json
// and registration.json (where present); a label that names no plane is an
// InputError. The textures' images are read by ReadTextures.
ReconFolder ReadReconstruction(const std::filesystem::path& dir);

// The textures the folder's planes.json names, from their RGBA files (alpha
// the mask); InputError where a file is not the texture planes.json describes.
std::vector<PlaneTexture> ReadTextures(const ReconFolder& folder);

}  // namespace envrecon
