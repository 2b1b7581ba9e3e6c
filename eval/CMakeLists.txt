# eval: metrics against ground truth, the evaluation of a reconstruction,
# the reference experiment and its report. It sees recon and sim.
envrecon_library(envrecon_eval
  SOURCES scan_metrics.cpp segmentation_metrics.cpp texture_metrics.cpp mosaic_metrics.cpp
          evaluate.cpp object_metrics.cpp experiment.cpp report.cpp settings.cpp sweep.cpp sweep_report.cpp sweep_slurm.cpp html.cpp figures.cpp folder_report.cpp
  DEPS envrecon_recon envrecon_sim PRIVATE_DEPS opencv_core opencv_imgproc opencv_quality yaml-cpp PkgConfig::CMARK)
