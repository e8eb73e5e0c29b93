// The source commit, from the header cmake/BuildCommit.cmake regenerates at every build (only on change).
#include "locoman/calibration/calibration.hpp"
#include "locoman_build_commit.hpp"

namespace locoman::calibration {
const char* buildCommit() noexcept { return LOCOMAN_BUILD_COMMIT; }
}  // namespace locoman::calibration
