# eval: metrics against ground truth and reports.
envrecon_library(envrecon_eval SOURCES scan_metrics.cpp segmentation_metrics.cpp DEPS envrecon_recon envrecon_sim)
