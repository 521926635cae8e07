// hoifit's version, as CMakeLists.txt's project(VERSION) sets it (HOIFIT_VERSION_STRING,
// a compile definition of hoifit_lib); result.json's settings and synth.json record it.
#pragma once

namespace hoifit {

#ifndef HOIFIT_VERSION_STRING
#error "HOIFIT_VERSION_STRING is set by CMakeLists.txt"
#endif
inline constexpr const char* kHoifitVersion = HOIFIT_VERSION_STRING;

}  // namespace hoifit
