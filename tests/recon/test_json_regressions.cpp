// Inputs the fuzzers found; each must stay a clean InputError.
#include <gtest/gtest.h>

#include "recon/data/dataset.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/text_io.h"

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

// JSON carries only UTF-8: text from YAML (rig files) is checked first
// (fuzz_rig_file found a stray byte that made nlohmann's dump throw).
TEST(JsonRegressions, TextIsCheckedToBeUtf8AsRfc3629DefinesIt) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("plain ascii"));
  EXPECT_TRUE(IsValidUtf8("\xC3\xA9t\xC3\xA9"));          // été
  EXPECT_TRUE(IsValidUtf8("\xE2\x82\xAC"));                // the euro sign
  EXPECT_TRUE(IsValidUtf8("\xF0\x9F\x98\x80"));            // U+1F600
  EXPECT_TRUE(IsValidUtf8("\xF4\x8F\xBF\xBF"));            // U+10FFFF, the last
  EXPECT_FALSE(IsValidUtf8("\x9E"));                        // a continuation byte alone
  EXPECT_FALSE(IsValidUtf8("\xC0\xAF"));                    // an overlong '/'
  EXPECT_FALSE(IsValidUtf8("\xE0\x80\xAF"));                // overlong, three bytes
  EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));                // a surrogate (U+D800)
  EXPECT_FALSE(IsValidUtf8("\xF4\x90\x80\x80"));            // beyond U+10FFFF
  EXPECT_FALSE(IsValidUtf8("\xE2\x82"));                    // cut short
  EXPECT_FALSE(IsValidUtf8("ab\xFF"));
}

}  // namespace
}  // namespace envrecon
