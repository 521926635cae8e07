#!/usr/bin/env bash
# hoifit tests: setup (packages + build), then the whole suite under ctest on Mesa's
# lavapipe (CPU Vulkan) with the Khronos validation layer on: a validation warning or error
# fails the test that caused it. HOIFIT_TEST_ICD=system tests the system's Vulkan driver
# instead (e.g. a GPU). Synchronisation validation is on too (HOIFIT_VALIDATION=sync; =1 for
# the core checks only).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh

if [ "${HOIFIT_TEST_ICD:-lavapipe}" = "lavapipe" ]; then
  icd=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
  [ -f "$icd" ] || { echo "test: lavapipe ICD $icd missing (package mesa-vulkan-drivers)"; exit 1; }
  export VK_ICD_FILENAMES="$icd" VK_DRIVER_FILES="$icd"
fi
export HOIFIT_VALIDATION=${HOIFIT_VALIDATION:-sync}
# The validation layer's own checks are independent of the thread count; keep lavapipe to
# the machine's cores so parallel tests do not oversubscribe.
export LP_NUM_THREADS=${LP_NUM_THREADS:-$(nproc)}

ctest --test-dir "${HOIFIT_BUILD_DIR:-build}" -j "$(nproc)" --output-on-failure "$@"
