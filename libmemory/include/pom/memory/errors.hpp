#pragma once
// Errors raised at the engine's boundaries. Every message names the input, the field and the
// rule it broke, so that a node can log it, count it and go on.

#include <stdexcept>
#include <string>

namespace pom {

//! Bad input from outside the engine: a malformed frame, a NaN pose, a mask of the wrong size,
//! a bad config key. The memory is never changed when one is thrown.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! Two features made by different models (or of different sizes) were compared.
class FeatureModelMismatch : public InputError {
 public:
  using InputError::InputError;
};

//! A memory update was refused as a whole (unknown object, stale revision, wrong role, ...).
class UpdateRejected : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! The persistent store failed (I/O, corrupt file, SQLite error).
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! A store's content breaks a rule of its schema (a TEXT where a REAL belongs, an infinite box,
//! an unknown STATE, a reference to a missing object, versions that disagree): the message names
//! the file, the table, the row and the column. Not a passing condition: reading again gives
//! the same answer.
class StoreCorrupt : public StoreError {
 public:
  using StoreError::StoreError;
};

}  // namespace pom
