#include "test_paths.hpp"

namespace locoman::testing {
const char* sourceDir() noexcept { return LOCOMAN_TESTING_SOURCE_DIR; }
const char* binaryDir() noexcept { return LOCOMAN_TESTING_BINARY_DIR; }
}  // namespace locoman::testing
