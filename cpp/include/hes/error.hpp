// The one exception type for bad input: it names the field path and the reason.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace hes {

// Text as it may appear in a message (docs/robustness.md, rule 7): valid UTF-8 without control
// characters on one line, at most `max_bytes` bytes. A byte that is not part of a valid UTF-8
// sequence, and any control character (a newline too), is written as \xHH; a longer text is cut
// (at a character boundary) and ends in "... (N bytes)".
std::string printable(const std::string& text, std::size_t max_bytes = 300);

// A number in a message: the shortest text that reads back exactly, in plain digits from 1e-4 to
// 1e15 (200000, not 2e+05), else with an exponent (1e+308).
std::string number_text(double x);
// A number given as command-line text (docs/robustness.md rule 1): a decimal number as in a cycle
// cell ([+-] digits [. digits] [e [+-] digits]; spaces around it allowed) or nan/inf/infinity
// (which the field's range then refuses by name); anything else, hexadecimal 0x10, 1_0 or 1,5
// included, is InputError(field, "not a decimal number: \"...\""). The same rule as hes.cli.
double option_number(const std::string& text, const std::string& field);
// [+-] digits [. digits] [e|E [+-] digits]: no hexadecimal, inf or nan (cycle cells, option values).
bool is_decimal(const std::string& s);

class InputError : public std::runtime_error {
public:
    InputError(std::string field, std::string reason)
        : InputError(Clean{printable(field, 120), printable(reason, 300)}) {}

    const std::string& field() const noexcept { return field_; }
    const std::string& reason() const noexcept { return reason_; }

private:
    struct Clean {
        std::string field, reason;
    };
    explicit InputError(Clean c)
        : std::runtime_error(c.field + ": " + c.reason), field_(std::move(c.field)), reason_(std::move(c.reason)) {}
    std::string field_;
    std::string reason_;
};

// An output file (or standard output) could not be written: full disk, file-size limit,
// permissions. Exit code 4 from the command lines (docs/robustness.md).
class OutputError : public std::runtime_error {
public:
    explicit OutputError(const std::string& what) : std::runtime_error(printable(what, 500)) {}
};

// A result that is not finite (NaN or infinity): the simulation diverged on input the
// validation accepted. Nothing is written; exit code 3 (docs/robustness.md).
class DivergedError : public std::runtime_error {
public:
    explicit DivergedError(const std::string& what) : std::runtime_error(printable(what, 500)) {}
};

// The largest input file read (vehicle, cycle): 64 MiB, far above any real one (a 10 Hz log of a
// day is ~20 MB); a larger file, or a device that never ends (/dev/zero), is refused unread.
constexpr std::size_t kMaxInputBytes = std::size_t(64) << 20;

// The whole file as bytes; a file that cannot be opened, a directory, or one above kMaxInputBytes
// is an InputError of "<role> file".
std::string read_input_file(const std::string& path, const std::string& role);

// Text input must be UTF-8: a UTF-16 or UTF-32 file (by its byte-order mark), a NUL byte (a binary
// file) or an invalid UTF-8 sequence is an InputError of `field` naming the line and byte.
void check_utf8_text(const std::string& bytes, const std::string& field);

}  // namespace hes
