// hes_cli: the standalone command line. Same options, same files and the same numbers as the
// Python `hes run`, because both call hes::run and hes::write_outputs.
#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hes/error.hpp"
#include "hes/run.hpp"

namespace {
// Exit code after writing standard output: 0, or 4 when it could not be written (a full device).
int flush_stdout() {
    errno = 0;
    if (std::fflush(stdout) == 0 && !std::ferror(stdout)) return 0;
    std::fprintf(stderr, "hes_cli: error: cannot write standard output (%s)\n", errno ? std::strerror(errno) : "write failed");
    return 4;
}
}  // namespace

int main(int argc, char** argv) {
    std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit is a failed write (exit 4), not a killed process
    std::vector<std::string> args(argv + 1, argv + argc);
    if (!args.empty() && args[0] == "run") args.erase(args.begin());  // `hes_cli run ...` == `hes run ...`
    std::reverse(args.begin(), args.end());                          // CLI11 takes them reversed

    CLI::App app{"HES heavy-duty vehicle CO2 simulator: one run of a vehicle over a driving cycle", "hes_cli run"};
    hes::RunRequest rq;
    std::string out_dir;
    bool no_steps = false, quiet = false, strict = false;
    // As text, read by hes::option_number (the rule hes run applies too), then checked by
    // hes::check_loading; used only when given.
    std::string payload_fraction, passengers;
    std::string vehicle_path, cycle_path;
    std::string model = "paper";
    std::vector<std::string> model_options;
    std::vector<std::string> whtc_weights;
    CLI::Option* vehicle_opt = app.add_option("vehicle", vehicle_path, "vehicle file (JSON); default: the embedded generic 6.3 l truck");
    CLI::Option* cycle_opt = app.add_option("--cycle", cycle_path, "cycle file (CSV); default: the embedded demonstration cycle");
    app.add_option("--out", out_dir, "directory for summary.json and steps.csv");
    CLI::Option* payload_opt =
        app.add_option("--payload-fraction", payload_fraction, "payload as a fraction of the maximum payload (0..1)");
    CLI::Option* passengers_opt = app.add_option("--passengers", passengers, "number of passengers at 65 kg each (0..1000)");
    app.add_option("--model", model, "model preset: paper (the HES paper, default) or vecto (VECTO 3.0.1 parity)");
    std::string shift_strategy;
    CLI::Option* shift_opt =
        app.add_option("--shift-strategy", shift_strategy, "the model option shift_strategy: hes (default) or vecto (VECTO's polygons)");
    app.add_option("--option", model_options, "model option KEY=VALUE over the preset (repeatable), e.g. fuel_map=bilinear");
    std::vector<std::string> whtc_weights_deprecated;
    app.add_option("--whtc-weights-outside-phases", whtc_weights,
                   "weights urban rural motorway (sum 1) of the engine's WHTC correction factors for steps outside named "
                   "phases (every step with --option whtc=weights); NOT the Table 2 phase weighting (that is hes certify --factors)")
        ->expected(3);
    app.add_option("--whtc-weights", whtc_weights_deprecated, "")->expected(3)->group("");  // old name, deprecated
    app.add_flag("--no-steps", no_steps, "summary only: do not record or write the per-step table");
    app.add_flag("--quiet", quiet, "do not print the summary");
    app.add_flag("--strict", strict,
                 "treat warnings (suspicious but valid input, docs/robustness.md) as errors: exit 2, nothing written");
    app.add_flag_callback("--version", [] { std::printf("hes %s\n", hes::version()); std::exit(flush_stdout()); }, "print the version");
    try {
        app.parse(args);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "hes_cli: error: %s\n", hes::printable(e.what()).c_str());
        return 2;
    }
    try {
        if (vehicle_opt->count()) rq.vehicle_path = vehicle_path;  // "" given is refused by hes::run
        if (cycle_opt->count()) rq.cycle_path = cycle_path;
        if (payload_opt->count()) rq.loading.payload_fraction = hes::option_number(payload_fraction, "payload_fraction");
        if (passengers_opt->count()) rq.loading.passengers = hes::option_number(passengers, "passengers");
        hes::check_loading(rq.loading);  // before any file is read
        rq.options.record_steps = !no_steps;
        std::vector<std::pair<std::string, std::string>> overrides;
        for (const std::string& kv : model_options) {
            const auto eq = kv.find('=');
            if (eq == std::string::npos) throw hes::InputError("option", "must be KEY=VALUE, got \"" + kv + "\"");
            overrides.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
        }
        if (shift_opt->count()) overrides.emplace_back("shift_strategy", shift_strategy);
        hes::set_model(rq.options, model, overrides);
        if (!whtc_weights_deprecated.empty()) {
            std::fputs("hes_cli: warning: --whtc-weights is deprecated, use --whtc-weights-outside-phases (it weights the "
                       "WHTC factors of steps outside named phases; the Table 2 phase weighting is hes certify)\n", stderr);
            if (whtc_weights.empty()) whtc_weights = whtc_weights_deprecated;
        }
        if (!whtc_weights.empty())
            hes::set_whtc_weights(rq.options, hes::option_number(whtc_weights[0], "whtc_weights"),
                                  hes::option_number(whtc_weights[1], "whtc_weights"), hes::option_number(whtc_weights[2], "whtc_weights"));

        rq.strict = strict;
        const hes::RunOutput out = hes::run(rq);  // with --strict, a warning is an InputError here
        for (const std::string& w : out.warnings) std::fprintf(stderr, "hes_cli: warning: %s\n", w.c_str());
        if (!out_dir.empty()) hes::write_outputs(out_dir, out);
        if (!quiet) std::fputs(hes::summary_text(out).c_str(), stdout);
        return flush_stdout();
    } catch (const hes::InputError& e) {
        std::fprintf(stderr, "hes_cli: error: %s\n", e.what());
        return 2;
    } catch (const hes::OutputError& e) {
        std::fprintf(stderr, "hes_cli: error: %s\n", e.what());
        return 4;
    } catch (const hes::DivergedError& e) {
        std::fprintf(stderr, "hes_cli: internal error: %s\n", e.what());
        return 3;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "hes_cli: internal error: %s (a bug: please report it with the inputs)\n",
                     hes::printable(e.what()).c_str());
        return 3;
    }
    return 0;
}
