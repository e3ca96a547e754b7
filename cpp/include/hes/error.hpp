// The one exception type for bad input: it names the field path and the reason.
#pragma once

#include <stdexcept>
#include <string>

namespace hes {

// The text of an error message as one line of valid UTF-8: control characters and bytes that are
// not part of a valid UTF-8 sequence become \xNN. Messages quote input text (a CSV cell, the
// JSON parser's "last read"), and a quoted stray byte made the message itself invalid UTF-8: the
// Python bindings then raised UnicodeDecodeError instead of the error (a fuzz finding).
inline std::string printable(const std::string& s) {
    std::string out;
    out.reserve(s.size());
    auto at = [&](std::size_t k) { return k < s.size() ? static_cast<unsigned char>(s[k]) : 0u; };
    auto cont = [](unsigned c, unsigned lo = 0x80, unsigned hi = 0xBF) { return c >= lo && c <= hi; };
    for (std::size_t i = 0; i < s.size();) {
        const unsigned c = at(i);
        std::size_t len = 0;
        if (c >= 0x20 && c < 0x7F) len = 1;
        else if (c >= 0xC2 && c <= 0xDF && cont(at(i + 1))) len = 2;
        else if (c >= 0xE0 && c <= 0xEF && cont(at(i + 1), c == 0xE0 ? 0xA0 : 0x80, c == 0xED ? 0x9F : 0xBF) && cont(at(i + 2))) len = 3;
        else if (c >= 0xF0 && c <= 0xF4 && cont(at(i + 1), c == 0xF0 ? 0x90 : 0x80, c == 0xF4 ? 0x8F : 0xBF) && cont(at(i + 2)) &&
                 cont(at(i + 3)))
            len = 4;
        if (len) {
            out.append(s, i, len);
            i += len;
        } else {
            static const char hex[] = "0123456789ABCDEF";
            out += "\\x";
            out += hex[c >> 4];
            out += hex[c & 15];
            ++i;
        }
    }
    return out;
}

class InputError : public std::runtime_error {
public:
    InputError(std::string field, std::string reason)
        : InputError(printable(field), printable(reason), 0) {}

    const std::string& field() const noexcept { return field_; }
    const std::string& reason() const noexcept { return reason_; }

private:
    InputError(std::string field, std::string reason, int)
        : std::runtime_error(field + ": " + reason), field_(std::move(field)), reason_(std::move(reason)) {}
    std::string field_;
    std::string reason_;
};

// An output file (or standard output) could not be written: full disk, file-size limit,
// permissions. Exit code 4 from the command lines (docs/robustness.md).
class OutputError : public std::runtime_error {
public:
    explicit OutputError(const std::string& what) : std::runtime_error(printable(what)) {}
};

// A result that is not finite (NaN or infinity): the simulation diverged on input the
// validation accepted. Nothing is written; exit code 3 (docs/robustness.md).
class DivergedError : public std::runtime_error {
public:
    explicit DivergedError(const std::string& what) : std::runtime_error(printable(what)) {}
};

// The whole file as bytes; a file that cannot be opened is an InputError of "<role> file".
std::string read_input_file(const std::string& path, const std::string& role);

}  // namespace hes
