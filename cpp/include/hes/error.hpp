// The one exception type for bad input: it names the field path and the reason.
#pragma once

#include <stdexcept>
#include <string>

namespace hes {

class InputError : public std::runtime_error {
public:
    InputError(std::string field, std::string reason)
        : std::runtime_error(field + ": " + reason), field_(std::move(field)), reason_(std::move(reason)) {}

    const std::string& field() const noexcept { return field_; }
    const std::string& reason() const noexcept { return reason_; }

private:
    std::string field_;
    std::string reason_;
};

// An output file (or standard output) could not be written: full disk, file-size limit,
// permissions. Exit code 4 from the command lines (docs/robustness.md).
class OutputError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// A result that is not finite (NaN or infinity): the simulation diverged on input the
// validation accepted. Nothing is written; exit code 3 (docs/robustness.md).
class DivergedError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// The whole file as bytes; a file that cannot be opened is an InputError of "<role> file".
std::string read_input_file(const std::string& path, const std::string& role);

}  // namespace hes
