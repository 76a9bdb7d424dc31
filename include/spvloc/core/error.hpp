// SPDX-License-Identifier: Apache-2.0
/// @file Typed exceptions thrown on bad input at the library's boundaries.
#pragma once

#include <stdexcept>
#include <string>

namespace spvloc {

/// Base of every exception spvloc throws; the message names the file, field or tensor.
class error : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

/// A file could not be opened, read or written.
class io_error : public error {
  public:
    using error::error;
};

/// A file or field has the wrong syntax, type or range.
class format_error : public error {
  public:
    using error::error;
};

/// A tensor or image has the wrong shape.
class shape_error : public error {
  public:
    using error::error;
};

/// Options, weights or caches that do not fit together.
class config_error : public error {
  public:
    using error::error;
};

} // namespace spvloc
