// Inputs the fuzzers found; each must stay a clean InputError.
#include <gtest/gtest.h>

#include "recon/data/dataset.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"

namespace envrecon {
namespace {

TEST(JsonRegressions, ANumberTooLargeForADoubleIsAnInputErrorNamingTheFile) {
  try {
    ParseJson("{\"fov_rad\": 3.141592653e89796}", "manifest.json");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("manifest.json: invalid JSON"), std::string::npos) << e.what();
  }
  auto read = [](const std::string& rel) -> std::string {
    if (rel == "manifest.json") return "{\"format\": 1e99999}";
    throw InputError(rel + ": missing");
  };
  EXPECT_THROW(ReadDatasetFrom(read, "ds"), InputError);
}

}  // namespace
}  // namespace envrecon
