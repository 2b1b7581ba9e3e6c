# eval: metrics against ground truth and reports.
envrecon_library(envrecon_eval SOURCES scan_metrics.cpp segmentation_metrics.cpp texture_metrics.cpp mosaic_metrics.cpp
  DEPS envrecon_recon envrecon_sim PRIVATE_DEPS opencv_core opencv_imgproc opencv_quality)
