// MXTP encoding and reassembly: the byte layout against an independent big-endian decode,
// encode/decode round trips, multi-datagram samples in any order, duplicates, reordering, loss, bad
// datagrams, and no allocation.
#include "locoman/mocap/mxtp.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

#include "alloc_counter.hpp"
#include "locoman/mocap/recording.hpp"
#include "mocap_test_util.hpp"

namespace locoman::mocap::mxtp {
namespace {

using Bytes = std::vector<std::uint8_t>;

// Independent big-endian readers (byte arithmetic, then memcpy into a float).
std::uint32_t be32(const Bytes& b, std::size_t o) {
  return static_cast<std::uint32_t>(b[o]) * 16777216u +
         static_cast<std::uint32_t>(b[o + 1]) * 65536u +
         static_cast<std::uint32_t>(b[o + 2]) * 256u + static_cast<std::uint32_t>(b[o + 3]);
}
float beFloat(const Bytes& b, std::size_t o) {
  const std::uint32_t u = be32(b, o);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

/// A sample with every field set to distinct, known values.
HumanSample knownSample(double t, int seed) {
  HumanSample s;
  s.t = t;
  s.has_segment_poses = s.has_joint_angles = s.has_com = true;
  for (int k = 0; k < kNumSegments; ++k) {
    s.segment_position[static_cast<std::size_t>(k)] =
        Eigen::Vector3d(0.01 * k + seed, -0.02 * k, 1.0 + 0.03 * k);
    s.segment_orientation[static_cast<std::size_t>(k)] = Eigen::Quaterniond(
        Eigen::AngleAxisd(0.1 * k + 0.01 * seed, Eigen::Vector3d(1, 2, 3 + k).normalized()));
  }
  for (int j = 0; j < kNumJoints; ++j) {
    s.joint_angles[static_cast<std::size_t>(j)] =
        Eigen::Vector3d(0.01 * j, -0.02 * j + 0.001 * seed, 0.5 - 0.03 * j);
  }
  s.com = Eigen::Vector3d(0.1 + seed, 0.2, 0.95);
  return s;
}

std::vector<Bytes> encodeAll(Encoder& e, const HumanSample& s, std::uint32_t counter) {
  const int n = e.encode(s, counter);
  std::vector<Bytes> out;
  for (int i = 0; i < n; ++i) {
    const auto d = e.datagram(i);
    out.emplace_back(d.begin(), d.end());
  }
  return out;
}

void expectSameSample(const HumanSample& sent, const HumanSample& got) {
  EXPECT_NEAR(got.t, std::round(sent.t * 1000.0) / 1000.0, 1e-12);
  ASSERT_EQ(got.has_segment_poses, sent.has_segment_poses);
  ASSERT_EQ(got.has_joint_angles, sent.has_joint_angles);
  ASSERT_EQ(got.has_com, sent.has_com);
  for (int k = 0; k < kNumSegments; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(got.segment_position[uk][c], sent.segment_position[uk][c],
                  1e-7 * std::max(1.0, std::abs(sent.segment_position[uk][c])));
    }
    EXPECT_NEAR(std::abs(got.segment_orientation[uk].dot(sent.segment_orientation[uk])), 1.0, 1e-6);
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const auto uj = static_cast<std::size_t>(j);
    for (int c = 0; c < 3; ++c) {
      // float32 of the angle in degrees: relative 6e-8.
      EXPECT_NEAR(got.joint_angles[uj][c], sent.joint_angles[uj][c],
                  1e-7 * std::max(1.0, std::abs(sent.joint_angles[uj][c])));
    }
  }
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(got.com[c], sent.com[c], 1e-7 * std::max(1.0, std::abs(sent.com[c])));
}

TEST(Mxtp, ByteLayoutOfPoseJointAndComDatagrams) {
  Encoder e;
  const HumanSample s = knownSample(12.3456, 0);
  const auto d = encodeAll(e, s, 0x01020304u);
  ASSERT_EQ(d.size(), 3u);
  // Type 02: 24 + 23 x 32 = 760 bytes, payload 736.
  const Bytes& pose = d[0];
  ASSERT_EQ(pose.size(), 760u);
  EXPECT_EQ(std::string(pose.begin(), pose.begin() + 6), "MXTP02");
  EXPECT_EQ(be32(pose, 6), 0x01020304u);
  EXPECT_EQ(pose[10], 0x80);  // single datagram: index 0, last
  EXPECT_EQ(pose[11], 23);
  EXPECT_EQ(be32(pose, 12), 12346u);  // ms, rounded
  EXPECT_EQ(pose[16], 0);
  EXPECT_EQ(pose[17], 23);
  EXPECT_EQ(pose[22] * 256 + pose[23], 736);
  for (int k = 0; k < kNumSegments; ++k) {
    const std::size_t o = 24 + 32 * static_cast<std::size_t>(k);
    EXPECT_EQ(be32(pose, o), static_cast<std::uint32_t>(k + 1));
    const auto uk = static_cast<std::size_t>(k);
    EXPECT_EQ(beFloat(pose, o + 4), static_cast<float>(s.segment_position[uk].x()));
    EXPECT_EQ(beFloat(pose, o + 12), static_cast<float>(s.segment_position[uk].z()));
    EXPECT_EQ(beFloat(pose, o + 16), static_cast<float>(s.segment_orientation[uk].w()));
    EXPECT_EQ(beFloat(pose, o + 28), static_cast<float>(s.segment_orientation[uk].z()));
  }
  // Type 20: 24 + 22 x 20 = 464 bytes; point IDs 256 x segment ID; degrees.
  const Bytes& joints = d[1];
  ASSERT_EQ(joints.size(), 464u);
  EXPECT_EQ(std::string(joints.begin(), joints.begin() + 6), "MXTP20");
  EXPECT_EQ(joints[11], 22);
  // jRightKnee (15): RightUpperLeg (16) -> RightLowerLeg (17).
  const std::size_t knee = 24 + 20 * 15;
  EXPECT_EQ(be32(joints, knee) / 256, 16u);
  EXPECT_EQ(be32(joints, knee + 4) / 256, 17u);
  EXPECT_NEAR(beFloat(joints, knee + 16), s.joint_angles[15].z() * 180.0 / std::numbers::pi, 1e-4);
  // Type 24: 24 + 12.
  const Bytes& com = d[2];
  ASSERT_EQ(com.size(), 36u);
  EXPECT_EQ(std::string(com.begin(), com.begin() + 6), "MXTP24");
  EXPECT_EQ(beFloat(com, 24), static_cast<float>(s.com.x()));
  EXPECT_EQ(beFloat(com, 32), static_cast<float>(s.com.z()));
  Header h;
  ASSERT_TRUE(decodeHeader(pose.data(), pose.size(), h));
  EXPECT_EQ(h.sample_counter, 0x01020304u);
  EXPECT_TRUE(h.last());
  EXPECT_EQ(h.index(), 0);
  EXPECT_EQ(h.payload_size, 736);
}

TEST(Mxtp, RoundTripOfARealRecordingSample) {
  const Recording rec = readRecording(testing::recordingsDir() / "T-N");
  Encoder e;
  Assembler a;
  for (std::size_t k : {std::size_t{0}, std::size_t{200}, rec.samples.size() - 1}) {
    const auto d = encodeAll(e, rec.samples[k], static_cast<std::uint32_t>(k + 1));
    Assembler::FeedResult r = Assembler::FeedResult::kRejected;
    for (const Bytes& b : d) r = a.feed(b.data(), b.size());
    ASSERT_EQ(r, Assembler::FeedResult::kSampleReady);
    EXPECT_EQ(a.sampleCounter(), k + 1);
    expectSameSample(rec.samples[k], a.sample());
  }
  EXPECT_EQ(a.statistics().samples, 3u);
  EXPECT_EQ(a.statistics().lost_samples, 200u - 1u + (rec.samples.size() - 1 - 200 - 1));
}

TEST(Mxtp, SplitSamplesReassembleInAnyOrder) {
  EncoderSettings es;
  es.segments_per_datagram = 5;  // 5 pose datagrams (5, 5, 5, 5, 3)
  es.joints_per_datagram = 7;    // 4 joint datagrams (7, 7, 7, 1)
  Encoder e;
  e.configure(es);
  Assembler a;
  std::mt19937 rng(7);
  for (std::uint32_t c = 10; c < 30; ++c) {
    const HumanSample s = knownSample(0.01 * c, static_cast<int>(c));
    auto d = encodeAll(e, s, c);
    ASSERT_EQ(d.size(), 10u);
    std::shuffle(d.begin(), d.end(), rng);
    for (std::size_t i = 0; i < d.size(); ++i) {
      const auto r = a.feed(d[i].data(), d[i].size());
      ASSERT_EQ(r, i + 1 == d.size() ? Assembler::FeedResult::kSampleReady
                                     : Assembler::FeedResult::kAccepted);
    }
    expectSameSample(s, a.sample());
  }
  EXPECT_EQ(a.statistics().samples, 20u);
  EXPECT_EQ(a.statistics().lost_samples, 0u);
  EXPECT_EQ(a.statistics().datagrams, 200u);
  EXPECT_EQ(e.datagram(4).size(), 24u + 3u * 32u);
}

TEST(Mxtp, ReorderedAndDuplicatedSequence) {
  EncoderSettings es;
  es.segments_per_datagram = 8;  // 3 + 1 + 1 = 5 datagrams per sample
  Encoder e;
  e.configure(es);
  std::vector<std::vector<Bytes>> samples;
  for (std::uint32_t c = 0; c < 12; ++c)
    samples.push_back(encodeAll(e, knownSample(0.1 * c, static_cast<int>(c)), c));
  // Interleave neighbouring samples: all of sample k+1 but its last datagram, then all of sample k,
  // then the rest. Duplicate every third datagram right away.
  std::vector<Bytes> stream;
  int dups = 0;
  auto push = [&](const Bytes& b) {
    stream.push_back(b);
    if (stream.size() % 3 == 0) {
      stream.push_back(b);
      ++dups;
    }
  };
  for (std::size_t k = 0; k + 1 < samples.size(); k += 2) {
    const auto& next = samples[k + 1];
    for (std::size_t i = 0; i + 1 < next.size(); ++i) push(next[i]);
    for (const Bytes& b : samples[k]) push(b);
    push(next.back());
  }
  Assembler a;
  std::vector<std::uint32_t> delivered;
  for (const Bytes& b : stream) {
    if (a.feed(b.data(), b.size()) == Assembler::FeedResult::kSampleReady)
      delivered.push_back(a.sampleCounter());
  }
  // Every sample is delivered, in counter order.
  ASSERT_EQ(delivered.size(), 12u);
  for (std::uint32_t c = 0; c < 12; ++c) EXPECT_EQ(delivered[c], c);
  const ReceiverStatistics& st = a.statistics();
  EXPECT_EQ(st.duplicates, static_cast<std::uint64_t>(dups));
  EXPECT_EQ(st.reordered,
            6u * 5u);  // the 5 datagrams of each even sample arrive after the odd one's
  EXPECT_EQ(st.lost_samples, 0u);
  EXPECT_EQ(st.incomplete_samples, 0u);
  // A datagram of an already delivered sample, and of an older one: rejected, counted.
  EXPECT_EQ(a.feed(samples[11][0].data(), samples[11][0].size()), Assembler::FeedResult::kRejected);
  EXPECT_EQ(a.feed(samples[3][0].data(), samples[3][0].size()), Assembler::FeedResult::kRejected);
  EXPECT_EQ(a.statistics().duplicates, static_cast<std::uint64_t>(dups) + 1);
  EXPECT_EQ(a.statistics().late, 1u);
}

TEST(Mxtp, LostDatagramsDropTheSampleAndAreCounted) {
  Encoder e;
  Assembler a;
  int delivered = 0;
  for (std::uint32_t c = 0; c < 10; ++c) {
    const auto d = encodeAll(e, knownSample(0.1 * c, 1), c);
    for (std::size_t i = 0; i < d.size(); ++i) {
      if (c == 3 && i == 1) continue;  // joint angles of sample 3 lost
      if (c == 6) continue;            // sample 6 lost entirely
      if (a.feed(d[i].data(), d[i].size()) == Assembler::FeedResult::kSampleReady) ++delivered;
    }
  }
  EXPECT_EQ(delivered, 8);
  EXPECT_EQ(a.statistics().lost_samples, 2u);
  EXPECT_EQ(a.statistics().incomplete_samples, 1u);
  // Without the requirement of joint angles, a pose + COM sample is complete.
  AssemblerSettings relaxed;
  relaxed.require_joint_angles = false;
  a.configure(relaxed);
  const auto d = encodeAll(e, knownSample(1.0, 1), 100);
  EXPECT_EQ(a.feed(d[0].data(), d[0].size()), Assembler::FeedResult::kAccepted);
  EXPECT_EQ(a.feed(d[2].data(), d[2].size()), Assembler::FeedResult::kSampleReady);
  EXPECT_TRUE(a.sample().has_segment_poses);
  EXPECT_FALSE(a.sample().has_joint_angles);
  EXPECT_TRUE(a.sample().has_com);
}

TEST(Mxtp, BadDatagramsAreRejectedAndCounted) {
  Encoder e;
  const auto good = encodeAll(e, knownSample(0.5, 2), 7);
  Assembler a;
  using R = Assembler::FeedResult;
  // Garbage and short input.
  const Bytes junk = {1,  2,  3,  4,  5,  6,  7,  8,  9,  10, 11, 12, 13,
                      14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25};
  EXPECT_EQ(a.feed(junk.data(), junk.size()), R::kRejected);
  EXPECT_EQ(a.feed(junk.data(), 0), R::kRejected);
  EXPECT_EQ(a.feed(nullptr, 100), R::kRejected);
  EXPECT_EQ(a.statistics().garbage, 3u);
  // Truncated: a header cut short; a payload cut short.
  EXPECT_EQ(a.feed(good[0].data(), 20), R::kRejected);
  EXPECT_EQ(a.feed(good[0].data(), good[0].size() - 1), R::kRejected);
  EXPECT_EQ(a.statistics().truncated, 2u);
  // Oversized: trailing bytes beyond the payload size.
  Bytes longer = good[0];
  longer.resize(longer.size() + 8, 0);
  EXPECT_EQ(a.feed(longer.data(), longer.size()), R::kRejected);
  EXPECT_EQ(a.statistics().oversized, 1u);
  // Wrong size: item count that does not match the payload.
  Bytes items = good[0];
  items[11] = 22;
  EXPECT_EQ(a.feed(items.data(), items.size()), R::kRejected);
  Bytes com_size = good[2];
  com_size[23] = 8;
  com_size.resize(32);
  EXPECT_EQ(a.feed(com_size.data(), com_size.size()), R::kRejected);
  EXPECT_EQ(a.statistics().wrong_size, 2u);
  // Invalid values: a NaN position, a non-unit quaternion, segment ID 0.
  Bytes nan = good[0];
  const std::uint32_t qnan = 0x7fc00000u;
  for (int b = 0; b < 4; ++b)
    nan[24 + 4 + static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(qnan >> (24 - 8 * b));
  EXPECT_EQ(a.feed(nan.data(), nan.size()), R::kRejected);
  Bytes quat = good[0];
  quat[24 + 16] = 0x40;  // w = 2.x
  EXPECT_EQ(a.feed(quat.data(), quat.size()), R::kRejected);
  Bytes id0 = good[0];
  id0[24 + 3] = 0;
  EXPECT_EQ(a.feed(id0.data(), id0.size()), R::kRejected);
  EXPECT_EQ(a.statistics().invalid_values, 3u);
  // Unknown type and another character: skipped, not errors.
  Bytes other_type = good[2];
  other_type[4] = '2';
  other_type[5] = '5';
  EXPECT_EQ(a.feed(other_type.data(), other_type.size()), R::kAccepted);
  Bytes other_char = good[2];
  other_char[16] = 1;
  EXPECT_EQ(a.feed(other_char.data(), other_char.size()), R::kAccepted);
  EXPECT_EQ(a.statistics().unknown_type, 1u);
  EXPECT_EQ(a.statistics().other_character, 1u);
  // None of that delivered anything; the good datagrams still assemble.
  EXPECT_FALSE(a.hasSample());
  R r = R::kRejected;
  for (const Bytes& b : good) r = a.feed(b.data(), b.size());
  EXPECT_EQ(r, R::kSampleReady);
  expectSameSample(knownSample(0.5, 2), a.sample());
}

TEST(Mxtp, RandomMutationsNeverCrashAndAreAllAccountedFor) {
  EncoderSettings es;
  es.segments_per_datagram = 6;
  Encoder e;
  e.configure(es);
  Assembler a;
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uint64_t fed = 0;
  for (std::uint32_t c = 0; c < 2000; ++c) {
    auto d = encodeAll(e, knownSample(0.01 * c, 3), c);
    for (Bytes& b : d) {
      const int mode = byte(rng) % 4;
      if (mode == 1) {
        b[static_cast<std::size_t>(byte(rng)) % b.size()] = static_cast<std::uint8_t>(byte(rng));
      } else if (mode == 2) {
        b.resize(static_cast<std::size_t>(byte(rng)) % b.size());
      } else if (mode == 3) {
        for (int k = 0; k < 8; ++k)
          b[static_cast<std::size_t>(byte(rng)) % b.size()] = static_cast<std::uint8_t>(byte(rng));
      }
      a.feed(b.data(), b.size());
      ++fed;
    }
  }
  const ReceiverStatistics& s = a.statistics();
  EXPECT_EQ(s.datagrams, fed);
  EXPECT_GT(s.samples, 0u);
  EXPECT_GT(s.truncated + s.garbage, 0u);
  // Every delivered sample has unit quaternions and finite values.
  for (const auto& q : a.sample().segment_orientation) EXPECT_NEAR(q.norm(), 1.0, 1e-9);
  EXPECT_TRUE(a.sample().com.allFinite());
}

TEST(Mxtp, EncodeAndFeedDoNotAllocate) {
  if (!testing::allocationCountingAvailable())
    GTEST_SKIP() << "allocation counting unavailable (sanitizer build)";
  EncoderSettings es;
  es.segments_per_datagram = 4;
  Encoder e;
  e.configure(es);
  Assembler a;
  const HumanSample s = knownSample(1.0, 4);
  std::uint64_t ready = 0;
  std::size_t allocations = 0;
  {
    testing::ScopedAllocationCount count;
    for (std::uint32_t c = 0; c < 500; ++c) {
      const int n = e.encode(s, c);
      for (int i = n - 1; i >= 0; --i) {  // reversed order within the sample
        const auto d = e.datagram(i);
        if (a.feed(d.data(), d.size()) == Assembler::FeedResult::kSampleReady) ++ready;
      }
      const auto d = e.datagram(0);
      a.feed(d.data(), d.size() - 3);  // and a truncated one
    }
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(ready, 500u);
  EXPECT_EQ(a.statistics().truncated, 500u);
}

TEST(Mxtp, EncoderSettingsAreChecked) {
  Encoder e;
  EncoderSettings es;
  es.segments_per_datagram = 0;
  EXPECT_THROW(e.configure(es), std::invalid_argument);
  es.segments_per_datagram = 23;
  es.joints_per_datagram = 23;
  EXPECT_THROW(e.configure(es), std::invalid_argument);
}

}  // namespace
}  // namespace locoman::mocap::mxtp

namespace locoman::mocap::mxtp {
namespace {

TEST(Mxtp, ACounterThatJumpsBackIsAStreamRestart) {
  Encoder e;
  Assembler a;
  auto sendSample = [&](std::uint32_t c) {
    Assembler::FeedResult r = Assembler::FeedResult::kRejected;
    const int n = e.encode(knownSample(0.01 * c, 0), c);
    for (int i = 0; i < n; ++i) r = a.feed(e.datagram(i).data(), e.datagram(i).size());
    return r;
  };
  for (std::uint32_t c = 5000; c < 5010; ++c)
    ASSERT_EQ(sendSample(c), Assembler::FeedResult::kSampleReady);
  // A little older: late. Far older: the sender restarted.
  EXPECT_EQ(sendSample(4990), Assembler::FeedResult::kRejected);
  EXPECT_EQ(sendSample(0), Assembler::FeedResult::kSampleReady);
  EXPECT_EQ(sendSample(1), Assembler::FeedResult::kSampleReady);
  EXPECT_EQ(a.statistics().restarts, 1u);
  EXPECT_EQ(a.statistics().late, 3u);
  EXPECT_EQ(a.sampleCounter(), 1u);
  // Counters wrap around 2^32 without a restart.
  Assembler w;
  std::uint64_t ready = 0;
  for (std::uint32_t c = 0xfffffffcu, k = 0; k < 8; ++c, ++k) {
    const int n = e.encode(knownSample(0.0, 0), c);
    for (int i = 0; i < n; ++i)
      ready +=
          w.feed(e.datagram(i).data(), e.datagram(i).size()) == Assembler::FeedResult::kSampleReady;
  }
  EXPECT_EQ(ready, 8u);
  EXPECT_EQ(w.statistics().restarts, 0u);
  EXPECT_EQ(w.statistics().lost_samples, 0u);
}

}  // namespace
}  // namespace locoman::mocap::mxtp
