// `envrecon report RECON_DIR [DATASET]`: report.md, report.html and their
// pictures (eval/figures.h) for a reconstruction folder, from what is on
// disk. Without the dataset: Table I, the planes (residuals, extents,
// textures) and the pictures from above; with it, also the views from its
// stations; with its ground truth, also the scores against the truth (each
// floor marked), the true scene rendered beside the model and Fig. 17.
#pragma once

#include <filesystem>
#include <string>

namespace envrecon::eval {

struct FolderReportResult {
  std::filesystem::path markdown, html;  // the files written
  size_t pictures = 0;
  bool scored = false;                   // against a ground truth
};

// Writes OUT/report.md, OUT/report.html and OUT/report/*.png. InputError
// naming the file for a folder that is not a reconstruction (or a dataset
// it does not belong to).
FolderReportResult WriteFolderReport(const std::filesystem::path& recon_dir, const std::filesystem::path& dataset_dir,
                                     const std::filesystem::path& out);

}  // namespace envrecon::eval
