// The whole reconstruction as one library call: a dataset (or a point
// cloud) to a result struct, as `envrecon reconstruct` runs it.
//
//   dataset ─► AssembleCloud ─► registration of the stations (when their
//   poses are not ground truth) ─► normals (eq. 3-4) ─► planes by the
//   paper's stages (Table I) ─► regions and contours ─► the photographs'
//   orientations refined (eq. 10-13) ─► plane textures (eq. 14)
//
// A cloud file skips the registration and the texturing. Writing the
// result's files (labels.ply, planes.json, the models, ...) is
// recon/io/recon_files.h's.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "recon/base/error.h"
#include "recon/data/cloud.h"
#include "recon/data/dataset.h"
#include "recon/geometry/normals.h"
#include "recon/geometry/object_mesh.h"
#include "recon/geometry/objects.h"
#include "recon/geometry/regions.h"
#include "recon/geometry/segment.h"
#include "recon/io/image_io.h"
#include "recon/registration/registration.h"
#include "recon/texture/sphere_mosaic.h"
#include "recon/texture/texture.h"
#include "recon/texture/view_refine.h"

namespace envrecon {

// Every setting of the reconstruction; each member is used by
// ReconstructDataset (a cloud leaves out registration, view_refine and
// texture, which need a dataset's stations and photographs).
struct ReconOptions {
  NormalOptions normals;
  SegmentOptions segment;
  RegionOptions regions;
  ObjectOptions objects;             // free-form objects from the points on no plane
  ObjectMeshOptions object_mesh;     // ... triangulated on the sphere of their station
  // Each station's photographs stitched on a sphere (the objects'
  // textures): for the stations that see an object, or with
  // sphere_mosaics_everywhere for every station with photographs.
  bool sphere_mosaics = true;
  bool sphere_mosaics_everywhere = false;
  SphereMosaicOptions sphere;
  TextureOptions texture;            // where the input has photographs (a dataset with images)
  ViewRefineOptions view_refine;     // ... whose orientations the mosaic alignment refines first
  RegistrationOptions registration;  // a dataset's stations
  int threads = 0;                   // normals and registration (0: all cores)
  // A station still being acquired (an acquisition that stopped: its lines
  // so far) is reconstructed as it is, and named in the result; without
  // this it is an InputError (`envrecon acquire --resume` completes it).
  bool allow_partial = false;
  // A 3DTK scan directory as input: the poses from scanNNN.frames (slam6d's
  // registration) rather than scanNNN.pose (recon/io/scan3dtk.h).
  bool frames_3dtk = false;
  void Check() const;                // throws OptionError
};

// A station's pose before and after the registration.
struct StationPose {
  std::string name;
  PoseSource pose_source = PoseSource::kManual;
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();       // the dataset's
  Eigen::Isometry3d registered = Eigen::Isometry3d::Identity();  // the model's (start where not registered)
  RegistrationResult registration;
};

// A photograph's pose as the poses gave it and as the texturing used it.
struct ViewPose {
  std::string file;  // the dataset's images/NAME.png
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d used = Eigen::Isometry3d::Identity();
  double correction_rad = 0;  // the angle between them
};

// The time of each step, seconds (the grouping's stages: segmentation.stats).
// With two threads or more the objects (objects_s, object_mesh_s) are found
// beside the regions, within regions_s's span.
struct ReconTimes {
  double assemble_s = 0, register_s = 0, normals_s = 0, segment_s = 0, regions_s = 0, objects_s = 0, object_mesh_s = 0;
  double read_images_s = 0, view_refine_s = 0, texture_s = 0, sphere_s = 0;
};

// What the reconstruction gives. Starts as a failure; success once every
// step ran (`message` says why not: the grouping found no plane, ...).
struct Reconstruction {
  bool success = false;
  std::string message = "not run";
  Cloud cloud;                         // the points the model is built from (registered poses)
  Normals normals;                     // per point
  Segmentation segmentation;           // labels, planes and the paper's Table I (segmentation.stats)
  std::vector<PlaneRegions> regions;   // per plane
  ObjectClusters objects;              // the free-form objects (recon/geometry/objects.h)
  std::vector<ObjectMesh> object_meshes;  // per object its mesh (recon/geometry/object_mesh.h)
  // The spherical mosaics (recon/texture/sphere_mosaic.h), and each one's
  // station (its index in the dataset, which is the station's grid).
  std::vector<SphereMosaic> spheres;
  std::vector<int> sphere_station;
  // Per station, where the stations were registered (empty otherwise).
  std::vector<StationPose> stations;
  // Per photograph (a dataset with a camera), and the mosaic alignment's
  // report where it refined their orientations.
  std::vector<ViewPose> views;
  std::optional<ViewRefineResult> view_refine;
  std::optional<TextureResult> textures;  // where the input had photographs
  // Stations taken while still being acquired (ReconOptions::allow_partial): name and lines.
  std::vector<std::pair<std::string, size_t>> partial_stations;
  ReconTimes times;
};

// A cloud's geometry: normals, grouping, regions. An unorganised cloud is
// grouped on voxel centroids and the labels carried back to its points.
Reconstruction ReconstructCloud(Cloud cloud, const ReconOptions& options);

// A dataset: its stations registered when the options ask for it
// (RegistrationWanted), then the geometry, then, with a camera, the
// photographs (read through `images`, by the dataset's file names) refined
// and made into textures. InputError for photographs that do not match the
// rig's camera, and for a station still being acquired unless the options
// allow it.
Reconstruction ReconstructDataset(const Dataset& dataset, const ImageSource& images, const ReconOptions& options);
// ... with the photographs read from the dataset's folder.
Reconstruction ReconstructDataset(const Dataset& dataset, const std::filesystem::path& dataset_dir,
                                  const ReconOptions& options);

// `input` a dataset folder (ReadDataset), a 3DTK scan directory
// (Read3dtkDirectory, as an unorganised cloud) or a point-cloud file (ReadCloudFile).
Reconstruction Reconstruct(const std::filesystem::path& input, const ReconOptions& options);

}  // namespace envrecon
