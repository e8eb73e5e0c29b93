// Fuzz target: BVH motion files (mocap::parseBvh: what readBvh runs on the file's text after its size check),
// then what the program does with a file that parsed: the MVN mapping, forward kinematics of every frame and the
// conversion to HumanSamples.
#include "fuzz_support.hpp"
#include "locoman/mocap/bvh_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  locoman::fuzz::expectCleanError([&] {
    const locoman::mocap::BvhMotion motion = locoman::mocap::parseBvh(locoman::fuzz::text(data, size), "input.bvh");
    (void)locoman::mocap::mapBvhToMvn(motion);
    locoman::mocap::BvhPose pose;
    for (int f = 0; f < motion.numFrames(); ++f) locoman::mocap::bvhForwardKinematics(motion, f, pose);
    (void)locoman::mocap::toHumanSamples(motion);
  });
  return 0;
}
