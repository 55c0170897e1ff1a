#pragma once
// Include this instead of <catch2/catch.hpp> in every test, AFTER every other include. Ceres pulls in glog, whose
// CHECK(condition) macro would otherwise replace Catch's CHECK (a failing glog CHECK aborts the
// process instead of recording a failure, and passing ones are not counted). glog is included
// first and its CHECK removed, so Catch's definition stands; later glog includes are no-ops
// thanks to its include guard. glog's CHECK_EQ, CHECK_NOTNULL, ... are unaffected.
#include <glog/logging.h>
#undef CHECK
#include <catch2/catch.hpp>
// A Ceres header included after this one fails to compile (it needs glog's CHECK), which is
// why it goes last: the mistake cannot pass silently.
