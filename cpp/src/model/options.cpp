// Model options: presets, KEY=VALUE parsing and describe(), all generated from HES_MODEL_OPTIONS.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "hes/error.hpp"
#include "hes/options.hpp"

namespace hes {

namespace {

template <class E>
struct Choice {
    const char* name;
    E value;
};

template <class E>
struct Choices;
#define HES_CHOICES(type, ...)                                   \
    template <>                                                  \
    struct Choices<type> {                                       \
        static constexpr Choice<type> list[] = {__VA_ARGS__};    \
    };
HES_CHOICE_NAMES(HES_CHOICES)
HES_CHOICES(bool, {"true", true}, {"false", false})
#undef HES_CHOICES

template <class E>
void parse(E& out, const std::string& key, const std::string& value) {
    std::string names;
    for (const auto& c : Choices<E>::list) {
        if (value == c.name) {
            out = c.value;
            return;
        }
        names += std::string(names.empty() ? "" : ", ") + c.name;
    }
    throw InputError("model." + key, "must be one of " + names + ", got \"" + value + "\"");
}

void parse(double& out, const std::string& key, const std::string& value) {
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || *end != '\0' || !(v >= 0 && v < 100)) throw InputError("model." + key, "must be a number in [0, 100)");
    out = v;
}

template <class E>
std::string format(E value) {
    for (const auto& c : Choices<E>::list)
        if (c.value == value) return c.name;
    return "?";
}

std::string format(double value) {  // the shortest text that reads back to the same double (hes verify re-runs from it)
    char text[32];
    const auto r = std::to_chars(text, text + sizeof text, value);
    return std::string(text, r.ptr);
}

}  // namespace

ModelOptions model_preset(const std::string& name) {
    ModelOptions m;
    if (name == "paper") return m;
    if (name != "vecto") throw InputError("model", "must be paper or vecto, got \"" + name + "\"");
#define HES_OPTION_PRESET(name, type, paper, vecto) m.name = vecto;
    HES_MODEL_OPTIONS(HES_OPTION_PRESET)
#undef HES_OPTION_PRESET
    return m;
}

void set_model_option(ModelOptions& m, const std::string& key, const std::string& value) {
#define HES_OPTION_PARSE(name, type, paper, vecto) \
    if (key == #name) return parse(m.name, key, value);
    HES_MODEL_OPTIONS(HES_OPTION_PARSE)
#undef HES_OPTION_PARSE
    std::string keys;
#define HES_OPTION_KEY(name, type, paper, vecto) keys += std::string(keys.empty() ? "" : ", ") + #name;
    HES_MODEL_OPTIONS(HES_OPTION_KEY)
#undef HES_OPTION_KEY
    throw InputError("model." + key, "unknown model option (" + keys + ")");
}

std::vector<std::pair<std::string, std::string>> describe(const ModelOptions& m) {
    std::vector<std::pair<std::string, std::string>> out;
#define HES_OPTION_DESCRIBE(name, type, paper, vecto) out.emplace_back(#name, format(m.name));
    HES_MODEL_OPTIONS(HES_OPTION_DESCRIBE)
#undef HES_OPTION_DESCRIBE
    return out;
}

void set_whtc_weights(Options& o, double urban, double rural, double motorway) {
    for (double w : {urban, rural, motorway})
        if (!(w >= 0 && w <= 1)) throw InputError("whtc_weights", "each weight must lie in [0, 1]");
    if (std::abs(urban + rural + motorway - 1) > 1e-9) throw InputError("whtc_weights", "must sum to 1");
    o.whtc_weight_urban = urban, o.whtc_weight_rural = rural, o.whtc_weight_motorway = motorway;
}

void set_model(Options& o, const std::string& preset, const std::vector<std::pair<std::string, std::string>>& overrides) {
    o.model = model_preset(preset);
    for (const auto& [key, value] : overrides) set_model_option(o.model, key, value);
}

}  // namespace hes
