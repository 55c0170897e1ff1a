// Catch2 main for tests on the real recordings in ../shared/data.
// When the folder is absent the whole executable reports itself skipped to ctest (exit 77,
// SKIP_RETURN_CODE), never passed.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include <cstdio>
#include <filesystem>

#include "data_path.h"

int main(int argc, char* argv[]) {
  const std::string root = raillomer::test::sharedDataRoot();
  if (root.empty() || !std::filesystem::is_directory(root)) {
    std::printf("SKIPPED: shared data folder '%s' is absent (set RAILLOMER_SHARED_DATA)\n",
                root.c_str());
    return 77;
  }
  return Catch::Session().run(argc, argv);
}
