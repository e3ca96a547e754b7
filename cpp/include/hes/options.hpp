// Model and run options. The model options are one table (HES_MODEL_OPTIONS): the struct, the
// "paper" and "vecto" presets, KEY=VALUE parsing (both command lines, Python) and describe() (the
// summary's options.model) are all generated from it, so a new option is one line there plus, for
// a new choice type, its enum and names below.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace hes {

// Choice types: the enum and the names files and command lines use, in one place each.
enum class RollingResistanceModel { Paper, VectoAxles };     // f_r as given | per axle with load correction
enum class AirDragModel { Paper, Vecto };                    // k held above 100 km/h | VECTO: extrapolated, exact step-mean power
enum class EngineInertiaModel { File, Vecto };               // the file's | 1.71 + 0.27 V[l]
enum class MapLookup { Bilinear, VectoTriangulated };        // row-wise bilinear | Delaunay (VECTO; no loss outside a loss map)
enum class Co2Basis { Paper, Vecto301, Vecto22 };            // 3.146/2.772 x corrected fuel | 3.16 x map fuel | 3.16 x corrected fuel
enum class StepScheme { MeanSpeed, VectoEndOfStep };         // powers at the step-mean speed | driveline at the end speed
enum class ClutchModel { Paper, Vecto };                     // slip at idle with a loss | VECTO's slip speed, power conserved
enum class WhtcWeighting { ByPhase, Weights };               // phase factor where named | the weights for every step
enum class DriverModel { Auto, Trace, Vecto };               // by the cycle | time-based trace | VECTO's distance-based driver
enum class ShiftStrategyModel { Hes, Vecto };                // the HES shift rules | VECTO's polygons with traction interruption
enum class TraceFollow { Time, Distance };                   // a time trace's speed at each time | at the position reached
#define HES_CHOICE_NAMES(X)                                                                                   \
    X(RollingResistanceModel, {"paper", RollingResistanceModel::Paper}, {"vecto_axles", RollingResistanceModel::VectoAxles}) \
    X(AirDragModel, {"paper", AirDragModel::Paper}, {"vecto", AirDragModel::Vecto})                          \
    X(EngineInertiaModel, {"file", EngineInertiaModel::File}, {"vecto", EngineInertiaModel::Vecto})          \
    X(MapLookup, {"bilinear", MapLookup::Bilinear}, {"vecto_triangulated", MapLookup::VectoTriangulated})    \
    X(Co2Basis, {"paper", Co2Basis::Paper}, {"vecto_3.0.1", Co2Basis::Vecto301}, {"vecto_2.2", Co2Basis::Vecto22}) \
    X(StepScheme, {"mean_speed", StepScheme::MeanSpeed}, {"vecto_end_of_step", StepScheme::VectoEndOfStep})  \
    X(ClutchModel, {"paper", ClutchModel::Paper}, {"vecto", ClutchModel::Vecto})                             \
    X(WhtcWeighting, {"by_phase", WhtcWeighting::ByPhase}, {"weights", WhtcWeighting::Weights})              \
    X(DriverModel, {"auto", DriverModel::Auto}, {"trace", DriverModel::Trace}, {"vecto", DriverModel::Vecto}) \
    X(ShiftStrategyModel, {"hes", ShiftStrategyModel::Hes}, {"vecto", ShiftStrategyModel::Vecto}) \
    X(TraceFollow, {"time", TraceFollow::Time}, {"distance", TraceFollow::Distance})

// Model options: member (= key), type, the paper's HES value (default), the VECTO 3.0.1 preset's
// value (vecto-model-notes; docs/model.md lists what each changes). Every run records its choices.
#define HES_MODEL_OPTIONS(X)                                                                              \
    X(rolling_resistance, RollingResistanceModel, RollingResistanceModel::Paper, RollingResistanceModel::VectoAxles) \
    X(air_drag, AirDragModel, AirDragModel::Paper, AirDragModel::Vecto)                                  \
    X(engine_inertia, EngineInertiaModel, EngineInertiaModel::File, EngineInertiaModel::Vecto)           \
    X(loss_maps, MapLookup, MapLookup::Bilinear, MapLookup::VectoTriangulated)                           \
    X(fuel_map, MapLookup, MapLookup::Bilinear, MapLookup::VectoTriangulated)                            \
    X(co2, Co2Basis, Co2Basis::Paper, Co2Basis::Vecto301)                                                \
    X(step, StepScheme, StepScheme::MeanSpeed, StepScheme::VectoEndOfStep)                               \
    X(clutch, ClutchModel, ClutchModel::Paper, ClutchModel::Vecto)                                       \
    X(whtc, WhtcWeighting, WhtcWeighting::ByPhase, WhtcWeighting::Weights)                               \
    X(impose_gears, bool, true, true)                 /* use the cycle's gear column when it has one */  \
    X(shift_strategy, ShiftStrategyModel, ShiftStrategyModel::Hes, ShiftStrategyModel::Hes) /* preset kept: docs/vecto.md */ \
    X(gearbox_inertia_kgm2, double, 0.0, 0.0)         /* at the gearbox input; VECTO declaration: 0 */ \
    X(driver, DriverModel, DriverModel::Auto, DriverModel::Auto) /* auto: trace on time cycles, vecto on distance cycles; a result records the one used */ \
    X(trace_follow, TraceFollow, TraceFollow::Time, TraceFollow::Time) /* distance: for traces of distance-based runs (docs/vecto.md) */

struct ModelOptions {
#define HES_OPTION_MEMBER(name, type, paper, vecto) type name = paper;
    HES_MODEL_OPTIONS(HES_OPTION_MEMBER)
#undef HES_OPTION_MEMBER
};

// "paper" (the defaults) or "vecto" (every VECTO 3.0.1 alternative); then key=value overrides,
// e.g. "fuel_map=bilinear". Throws InputError naming the key.
ModelOptions model_preset(const std::string& name);
void set_model_option(ModelOptions& m, const std::string& key, const std::string& value);
std::vector<std::pair<std::string, std::string>> describe(const ModelOptions& m);

struct Options {
    bool record_steps = true;
    // WHTC weights (urban, rural, motorway) for steps outside named phases, or for every step
    // with WhtcWeighting::Weights (VECTO's per-mission weighting).
    double whtc_weight_urban = 1.0 / 3, whtc_weight_rural = 1.0 / 3, whtc_weight_motorway = 1.0 / 3;
    ModelOptions model;
};

// Validates (non-negative, summing to 1) and sets the WHTC weights; InputError "whtc_weights".
void set_whtc_weights(Options& o, double urban, double rural, double motorway);
// The model preset, then KEY=VALUE overrides: the form both command lines and Python take.
void set_model(Options& o, const std::string& preset, const std::vector<std::pair<std::string, std::string>>& overrides);

}  // namespace hes
