// Text and bytes at the edges (docs/robustness.md, rule 7): messages that are one line of valid
// UTF-8, input files read with a size limit, text inputs checked to be UTF-8.
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <fstream>

#include <fcntl.h>
#include <unistd.h>
#include <cerrno>

#include "hes/error.hpp"

namespace hes {

namespace {

// Length of the valid UTF-8 sequence starting at s[i] (1..4), or 0 when it is not one (overlong
// forms, surrogates and code points above U+10FFFF included).
std::size_t utf8_length(const std::string& s, std::size_t i) {
    const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
    const unsigned char c = b(i);
    if (c < 0x80) return 1;
    std::size_t n;
    unsigned lo = 0x80, hi = 0xBF;
    if (c >= 0xC2 && c <= 0xDF) n = 2;
    else if (c >= 0xE0 && c <= 0xEF) n = 3, lo = c == 0xE0 ? 0xA0 : 0x80, hi = c == 0xED ? 0x9F : 0xBF;
    else if (c >= 0xF0 && c <= 0xF4) n = 4, lo = c == 0xF0 ? 0x90 : 0x80, hi = c == 0xF4 ? 0x8F : 0xBF;
    else return 0;
    if (i + n > s.size()) return 0;
    if (b(i + 1) < lo || b(i + 1) > hi) return 0;
    for (std::size_t k = 2; k < n; ++k)
        if (b(i + k) < 0x80 || b(i + k) > 0xBF) return 0;
    return n;
}

}  // namespace

std::string number_text(double x) {
    char buf[64];
    const double a = std::abs(x);
    const bool plain = a == 0 || (a >= 1e-4 && a < 1e15);
    const auto r = plain ? std::to_chars(buf, buf + sizeof buf, x, std::chars_format::fixed) : std::to_chars(buf, buf + sizeof buf, x);
    return std::string(buf, r.ptr);
}

// A decimal number: [+-] digits [. digits] [e|E [+-] digits], at least one digit before the
// exponent. Hexadecimal (0x1A), "inf", "nan" and the like are not (cycle cells, option values).
bool is_decimal(const std::string& s) {
    std::size_t i = 0, n = s.size(), digits = 0;
    if (i < n && (s[i] == '+' || s[i] == '-')) ++i;
    while (i < n && std::isdigit(static_cast<unsigned char>(s[i]))) ++i, ++digits;
    if (i < n && s[i] == '.') {
        ++i;
        while (i < n && std::isdigit(static_cast<unsigned char>(s[i]))) ++i, ++digits;
    }
    if (digits == 0) return false;
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        ++i;
        if (i < n && (s[i] == '+' || s[i] == '-')) ++i;
        std::size_t e = 0;
        while (i < n && std::isdigit(static_cast<unsigned char>(s[i]))) ++i, ++e;
        if (e == 0) return false;
    }
    return i == n;
}

double option_number(const std::string& text, const std::string& field) {
    const auto b = text.find_first_not_of(" \t");
    const std::string s = b == std::string::npos ? "" : text.substr(b, text.find_last_not_of(" \t") - b + 1);
    std::string word;
    for (std::size_t i = (!s.empty() && (s[0] == '+' || s[0] == '-')) ? 1 : 0; i < s.size(); ++i)
        word += static_cast<char>(std::tolower(static_cast<unsigned char>(s[i])));
    const bool negative = !s.empty() && s[0] == '-';
    if (word == "nan") return std::nan("");
    if (word == "inf" || word == "infinity") return negative ? -HUGE_VAL : HUGE_VAL;
    if (!is_decimal(s) || s.size() > 40) throw InputError(field, "not a decimal number: \"" + text + "\"");
    return std::strtod(s.c_str(), nullptr);  // beyond a double: +-inf, refused by the field's range
}

std::string printable(const std::string& text, std::size_t max_bytes) {
    std::string out;
    out.reserve(std::min(text.size(), max_bytes) + 16);
    std::size_t i = 0;
    while (i < text.size()) {
        const std::size_t n = utf8_length(text, i);
        const unsigned char c = static_cast<unsigned char>(text[i]);
        std::string piece;
        const bool control = n == 1 && (c < 0x20 || c == 0x7F);
        const bool c1 = n == 2 && c == 0xC2 && static_cast<unsigned char>(text[i + 1]) < 0xA0;  // U+0080..U+009F
        const unsigned u = n == 3 ? ((c & 0x0Fu) << 12) | ((static_cast<unsigned char>(text[i + 1]) & 0x3Fu) << 6) |
                                        (static_cast<unsigned char>(text[i + 2]) & 0x3Fu)
                                  : 0;
        // Valid UTF-8 that still breaks the line or turns the text around on a terminal or in a
        // viewer: the line and paragraph separators U+2028/U+2029 (a line end for Python's
        // splitlines, JavaScript and many editors) and the bidirectional embeddings, overrides and
        // isolates U+202A..U+202E, U+2066..U+2069 (which make a message read other than its bytes).
        const bool breaking = u == 0x2028 || u == 0x2029 || (u >= 0x202A && u <= 0x202E) || (u >= 0x2066 && u <= 0x2069);
        if (n == 0 || control || c1) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02X", c);
            piece = buf;
            i += 1;
        } else if (breaking) {
            char buf[12];
            std::snprintf(buf, sizeof buf, "\\u%04X", u);
            piece = buf;
            i += n;
        } else {
            piece = text.substr(i, n);
            i += n;
        }
        if (out.size() + piece.size() > max_bytes) {
            out += "... (" + std::to_string(text.size()) + " bytes)";
            return out;
        }
        out += piece;
    }
    return out;
}

void check_utf8_text(const std::string& bytes, const std::string& field) {
    auto starts = [&](const char* bom, std::size_t n) { return bytes.size() >= n && std::memcmp(bytes.data(), bom, n) == 0; };
    if (starts("\xFF\xFE\x00\x00", 4) || starts("\x00\x00\xFE\xFF", 4))
        throw InputError(field, "is UTF-32 text; save it as UTF-8");
    if (starts("\xFF\xFE", 2) || starts("\xFE\xFF", 2)) throw InputError(field, "is UTF-16 text; save it as UTF-8");
    std::size_t line = 1;
    for (std::size_t i = 0; i < bytes.size();) {
        const unsigned char c = static_cast<unsigned char>(bytes[i]);
        if (c == 0)
            throw InputError(field, "holds a NUL byte at line " + std::to_string(line) + " (a binary file, or UTF-16 without a "
                                    "byte-order mark?); text input must be UTF-8");
        const std::size_t n = utf8_length(bytes, i);
        if (n == 0) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "0x%02X", c);
            throw InputError(field, std::string("is not valid UTF-8: byte ") + buf + " at line " + std::to_string(line) +
                                        " (save the file as UTF-8)");
        }
        if (c == '\n') ++line;
        i += n;
    }
}

std::string read_input_file(const std::string& path, const std::string& role) {
    const std::string field = role + " file";
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw InputError(field, "\"" + path + "\" is a directory");
    // Opened without blocking: a named pipe (FIFO) that no program writes to would otherwise block
    // the open for ever (a hang, not an error). Reading then blocks as usual, so a pipe that is
    // written (`--cycle /dev/stdin`, `<(cat cycle.csv)`) is read to its end; one without a writer
    // reads as empty and is refused as such by the parser.
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    // The reason as strerror words it, which is also what Python's OSError.strerror carries, so
    // hes.simulate and the command lines give the same line for the same file.
    if (fd < 0) throw InputError(field, "cannot open \"" + path + "\" (" + std::generic_category().message(errno) + ")");
    const int flags = ::fcntl(fd, F_GETFL);
    if (flags >= 0) ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
    // Read at most one byte more than the limit, so a device that never ends is not read to the end.
    std::string bytes;
    char buf[1 << 16];
    int read_errno = 0;
    while (bytes.size() <= kMaxInputBytes) {
        const ssize_t got = ::read(fd, buf, sizeof buf);
        if (got < 0) {
            if (errno == EINTR) continue;
            if (errno == EAGAIN) break;  // a pipe without a writer that stayed non-blocking
            read_errno = errno;
            break;
        }
        if (got == 0) break;
        bytes.append(buf, static_cast<std::size_t>(got));
    }
    ::close(fd);
    if (bytes.size() > kMaxInputBytes)
        throw InputError(field, "\"" + path + "\" is larger than the input limit of " + std::to_string(kMaxInputBytes >> 20) +
                                    " MiB");
    if (read_errno != 0)
        throw InputError(field, "cannot read \"" + path + "\" (" + std::generic_category().message(read_errno) + ")");
    return bytes;
}

}  // namespace hes
