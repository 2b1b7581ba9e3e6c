#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/io/ply.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

TEST(Ply, LabelsRoundTrip) {
  test::TempDir tmp;
  std::vector<Eigen::Vector3d> pts = {{1.5, -2.25, 3}, {0, 0, 0}, {-7, 8.5, 1e-3}};
  std::vector<int32_t> label = {4, -1, 0};
  WriteLabelsPly(tmp / "l.ply", pts, label);
  const PlyPoints back = ReadPly(tmp / "l.ply");
  ASSERT_EQ(back.points.size(), 3u);
  for (size_t i = 0; i < 3; ++i) EXPECT_LT((back.points[i] - pts[i]).norm(), 1e-6);
  EXPECT_EQ(back.plane, label);
  EXPECT_TRUE(back.scan.empty());
}

// Written in pieces of 65,536 vertices: 150,001 points (two whole pieces
// and one of 18,929) read back exactly (float coordinates), each label
// where it was; the file its header plus 16 bytes a vertex.
TEST(Ply, LabelsOfManyPointsAreWrittenInPiecesAndReadBackWhole) {
  test::TempDir tmp;
  std::vector<Eigen::Vector3d> pts(150001);
  std::vector<int32_t> label(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    pts[i] = Eigen::Vector3d(0.25 * static_cast<double>(i % 1000), -0.5 * static_cast<double>(i / 1000), 0.125 * static_cast<double>(i % 7));
    label[i] = static_cast<int32_t>(i % 13) - 1;
  }
  WriteLabelsPly(tmp / "many.ply", pts, label);
  const PlyPoints back = ReadPly(tmp / "many.ply");
  ASSERT_EQ(back.points.size(), pts.size());
  for (size_t i = 0; i < pts.size(); ++i) ASSERT_EQ(back.points[i], pts[i]) << i;  // all exact in float
  EXPECT_EQ(back.plane, label);
  EXPECT_FALSE(std::filesystem::exists(tmp / "many.ply.tmp"));
  EXPECT_THROW(WriteLabelsPly(tmp / "bad.ply", pts, std::vector<int32_t>(3)), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(tmp / "bad.ply"));
}

// A file written piece by piece replaces the old one only when committed:
// abandoned (an exception on the way), the old file stays as it was and
// no temporary is left beside it.
TEST(AtomicFileWriter, ReplacesOnlyWhenCommitted) {
  test::TempDir tmp;
  const std::filesystem::path p = tmp / "f.txt";
  WriteFileAtomic(p, "old");
  try {
    AtomicFileWriter w(p);
    w.Write("new, half written");
    throw std::runtime_error("stopped on the way");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(test::ReadFile(p), "old");
  EXPECT_FALSE(std::filesystem::exists(tmp / "f.txt.tmp"));
  {
    AtomicFileWriter w(p);
    w.Write("new, ");
    w.Write(std::string("whole"));
    w.Commit();
    EXPECT_THROW(w.Write("more"), InputError);
  }
  EXPECT_EQ(test::ReadFile(p), "new, whole");
  EXPECT_THROW(AtomicFileWriter(tmp / "no_such_folder" / "f.txt"), InputError);
}

TEST(Ply, AsciiAndBigEndianWithGridAndOtherElements) {
  const std::string ascii =
      "ply\nformat ascii 1.0\ncomment test\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\n"
      "property int scan\nproperty int beam\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n1 2 3 0 5 255\n4 5 6 1 6 0\n3 0 1 1\n";
  const PlyPoints a = ParsePly(ascii, "a.ply");
  ASSERT_EQ(a.points.size(), 2u);
  EXPECT_EQ(a.points[1], Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(a.scan, (std::vector<int32_t>{0, 1}));
  EXPECT_EQ(a.beam, (std::vector<int32_t>{5, 6}));
  // The same first vertex, big-endian floats.
  std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (float f : {1.0f, 2.0f, 3.0f}) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    for (int s = 24; s >= 0; s -= 8) be.push_back(static_cast<char>((u >> s) & 0xFF));
  }
  EXPECT_EQ(ParsePly(be, "be.ply").points[0], Eigen::Vector3d(1, 2, 3));
}

// Binary records of fixed size are read at their fields' offsets: every
// scalar type, fields in any order, other properties and a face element with
// lists skipped, in both byte orders; the same points as the ascii file.
TEST(Ply, FixedSizeBinaryRecordsOfEveryTypeReadAsTheAsciiOnes) {
  for (const bool big : {false, true}) {
    std::string f = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                    " 1.0\nelement vertex 2\nproperty uchar red\nproperty double z\nproperty short beam\nproperty float x\n"
                    "property uint scan\nproperty int y\nproperty char plane\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    auto put = [&](const auto v) {
      char b[sizeof v];
      std::memcpy(b, &v, sizeof v);
      if (big) std::reverse(b, b + sizeof v);
      f.append(b, sizeof v);
    };
    for (int r = 0; r < 2; ++r) {
      put(uint8_t(200)), put(double(3.25 + r)), put(int16_t(5 + r)), put(float(-1.5f - float(r))), put(uint32_t(7 + r)), put(int32_t(-4 + r)),
          put(int8_t(r - 1));
    }
    put(uint8_t(3)), put(int32_t(0)), put(int32_t(1)), put(int32_t(0));
    const PlyPoints p = ParsePly(f, "b.ply");
    ASSERT_EQ(p.points.size(), 2u) << big;
    EXPECT_EQ(p.points[0], Eigen::Vector3d(-1.5, -4, 3.25));
    EXPECT_EQ(p.points[1], Eigen::Vector3d(-2.5, -3, 4.25));
    EXPECT_EQ(p.scan, (std::vector<int32_t>{7, 8}));
    EXPECT_EQ(p.beam, (std::vector<int32_t>{5, 6}));
    EXPECT_EQ(p.plane, (std::vector<int32_t>{-1, 0}));
  }
}

void ExpectPlyError(const std::string& text, const std::string& where) {
  test::ExpectInputError([&] { ParsePly(text, "bad.ply"); }, where);
}

TEST(Ply, MalformedFilesNameTheLineOrByte) {
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  ExpectPlyError("plx\n", "bad.ply:1:");
  ExpectPlyError("ply\nformat ascii 1.0\nelement vertex 2\nproperty quad x\n", "bad.ply:4: unknown property type");
  ExpectPlyError(head + "1 2 3\n", "bad.ply:9: file ends after 1 of 2");
  ExpectPlyError(head + "1 2 3\n4 five 6\n", "bad.ply:9:");
  ExpectPlyError("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n", "needs x, y and z");
  ExpectPlyError("ply\nformat binary_little_endian 1.0\nelement vertex 17179869184\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n" + std::string(12, '\0'), "(truncated)");
  ExpectPlyError("ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n" +
                     std::string(20, '\0'),
                 "bad.ply: byte 135: file ends inside vertex record 1 of 2 (truncated)");
}

}  // namespace
}  // namespace envrecon
