#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hw/ptu.h"
#include "hw/tmcl.h"
#include "recon/base/error.h"

namespace envrecon::hw {
namespace {

TEST(Tmcl, CommandsAreNineBytesWithTheirSumAndRoundTrip) {
  // MVP ABS motor 0 to 1000 microsteps at module 1: 01 04 00 00 00 00 03 E8,
  // checksum 0x01 + 0x04 + 0x03 + 0xE8 = 0xF0.
  const TmclFrame mvp = EncodeTmcl(TmclMoveTo(1000));
  EXPECT_EQ(mvp, (TmclFrame{0x01, 0x04, 0x00, 0x00, 0x00, 0x00, 0x03, 0xE8, 0xF0}));
  const TmclFrame gap = EncodeTmcl(TmclGetActualPosition());
  EXPECT_EQ(gap, (TmclFrame{0x01, 0x06, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08}));
  for (int32_t v : {0, 1, -1, 123456789, -2000000000}) {
    const TmclRequest back = DecodeTmclRequest(EncodeTmcl(TmclMoveTo(v, 3, 1)));
    EXPECT_EQ(back.value, v);
    EXPECT_EQ(back.address, 3);
    EXPECT_EQ(back.motor, 1);
    EXPECT_EQ(back.command, TmclCommand::kMoveToPosition);
  }
  EXPECT_EQ(EncodeTmcl(TmclSetMaxSpeed(800))[2], 4);
  EXPECT_EQ(EncodeTmcl(TmclSetMaxAcceleration(100))[2], 5);
  EXPECT_EQ(EncodeTmcl(TmclReferenceSearch(2))[1], 13);
  EXPECT_THROW(TmclReferenceSearch(3), OptionError);
  // Replies: a position read back, a status that is not success, a wrong checksum.
  TmclReply r{2, 1, 100, 6, -4321};
  const TmclFrame rf = EncodeTmcl(r);
  const TmclReply rb = DecodeTmclReply(rf);
  EXPECT_EQ(rb.value, -4321);
  EXPECT_TRUE(rb.ok());
  TmclFrame bad = rf;
  bad[6] ^= 0x01;
  EXPECT_THROW(DecodeTmclReply(bad), InputError);
  r.status = 4;
  EXPECT_FALSE(DecodeTmclReply(EncodeTmcl(r)).ok());
  EXPECT_EQ(TmclStatusText(4), "invalid value");
}

TEST(Ptu, CommandsAndRepliesInVerboseTerseAndEchoedForms) {
  EXPECT_EQ(PtuSetPosition(PtuAxis::kPan, -300), "PP-300 ");
  EXPECT_EQ(PtuSetPosition(PtuAxis::kTilt, 45), "TP45 ");
  EXPECT_EQ(PtuQueryPosition(PtuAxis::kTilt), "TP ");
  EXPECT_EQ(PtuQueryResolution(PtuAxis::kPan), "PR ");
  EXPECT_EQ(PtuQueryMinimum(PtuAxis::kPan), "PN ");
  EXPECT_EQ(PtuQueryMaximum(PtuAxis::kTilt), "TX ");
  const PtuReply v = ParsePtuReply("* Current Pan position is -300");
  EXPECT_TRUE(v.ok);
  ASSERT_TRUE(v.number.has_value());
  EXPECT_EQ(*v.number, -300);
  EXPECT_EQ(*ParsePtuReply("* 1250").number, 1250);
  EXPECT_EQ(*ParsePtuReply("PP * 17").number, 17);  // echo on: the command comes back first
  const PtuReply res = ParsePtuReply("* 185.142857 seconds arc per position");
  ASSERT_TRUE(res.number.has_value());
  EXPECT_NEAR(PtuRadiansPerPosition(*res.number) * 180 / std::numbers::pi, 0.0514286, 1e-6);
  const PtuReply err = ParsePtuReply("! Maximum allowable Pan position is 3090");
  EXPECT_FALSE(err.ok);
  EXPECT_EQ(*err.number, 3090);
  EXPECT_TRUE(ParsePtuReply("*").ok);
  EXPECT_FALSE(ParsePtuReply("*").number.has_value());
  EXPECT_FALSE(ParsePtuReply("* 3 or 4").number.has_value());  // not one number
  EXPECT_THROW(ParsePtuReply("garbage"), InputError);
}

TEST(Ptu, LinesSplitAtLfInAnyReadsAndRunawayLinesAreDropped) {
  PtuLines lines(32);
  lines.Feed("* 10");
  EXPECT_FALSE(lines.Next().has_value());
  lines.Feed("0\r\n* Current Tilt");
  EXPECT_EQ(*lines.Next(), "* 100");
  EXPECT_FALSE(lines.Next().has_value());
  lines.Feed(" position is 5\r\n");
  EXPECT_EQ(*lines.Next(), "* Current Tilt position is 5");
  lines.Feed(std::string(40, 'z'));  // noise with no end
  EXPECT_FALSE(lines.Next().has_value());
  lines.Feed(std::string(40, 'z') + "\n*\r\n");
  EXPECT_EQ(*lines.Next(), "*");
  EXPECT_EQ(lines.dropped(), 1u);
}

}  // namespace
}  // namespace envrecon::hw
