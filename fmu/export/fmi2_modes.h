/* fmi2_modes.h -- the FMI 2.0 co-simulation state machine of the prhts FMUs.
 *
 * The rules of the one FMI front end (fmi2Functions.c) of both pairs.  As in the Modelica
 * Reference-FMUs, each
 * instance is in one mode and each function has a mask of the modes it is allowed in,
 * checked on entry; the layer, never the model code behind it, moves the instance from
 * mode to mode.  The rules of FMU states are here too: the mode a state records and the
 * mode its restore leaves (FMI 2.0: a state restores the mode it was taken in).
 */
#ifndef PRHTS_FMI2_MODES_H
#define PRHTS_FMI2_MODES_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INITIALIZATION = 1 << 1,
    MODE_STEP_COMPLETE = 1 << 2,
    MODE_TERMINATED = 1 << 3,
    MODE_ERROR = 1 << 4
};
#define MODE_ANY                                                                               \
    (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_TERMINATED | MODE_ERROR)
/* where fmi2SetXXX and fmi2SetRealInputDerivatives may set a variable */
#define MODE_SETTABLE (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE)
/* values are there to read from Initialization Mode on (FMI 2.0 section 4.2.4: not in
 * Instantiated; in Error they may be the failed step's) */
#define MODE_READABLE (MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_TERMINATED | MODE_ERROR)

/* The modes each function may be called in, once for both variants (FMI 2.0 section
 * 4.2.4, Co-Simulation; the Modelica Reference-FMUs' masks): MODES(f) gives a function's
 * name and mask from one token.  The setters enter in any mode and judge each variable by
 * MODE_SETTABLE and its causality. */
#define MODES(f) #f, MODES_##f
#define MODES_fmi2SetDebugLogging MODE_ANY
#define MODES_fmi2SetupExperiment MODE_INSTANTIATED
#define MODES_fmi2EnterInitializationMode MODE_INSTANTIATED
#define MODES_fmi2ExitInitializationMode MODE_INITIALIZATION
#define MODES_fmi2Terminate MODE_STEP_COMPLETE
#define MODES_fmi2Reset MODE_ANY
#define MODES_fmi2GetReal MODE_READABLE
#define MODES_fmi2GetInteger MODE_READABLE
#define MODES_fmi2GetBoolean MODE_READABLE
#define MODES_fmi2GetString MODE_READABLE
#define MODES_fmi2SetReal MODE_ANY
#define MODES_fmi2SetInteger MODE_ANY
#define MODES_fmi2SetBoolean MODE_ANY
#define MODES_fmi2SetString MODE_ANY
#define MODES_fmi2SetRealInputDerivatives MODE_ANY
#define MODES_fmi2GetRealOutputDerivatives (MODE_STEP_COMPLETE | MODE_TERMINATED | MODE_ERROR)
#define MODES_fmi2DoStep MODE_STEP_COMPLETE
#define MODES_fmi2CancelStep MODE_ANY
#define MODES_fmi2GetStatus MODE_ANY
#define MODES_fmi2GetRealStatus MODE_ANY
#define MODES_fmi2GetIntegerStatus MODE_ANY
#define MODES_fmi2GetBooleanStatus MODE_ANY
#define MODES_fmi2GetStringStatus MODE_ANY
#define MODES_fmi2GetDirectionalDerivative MODE_ANY
#define MODES_fmi2GetFMUstate MODE_ANY
#define MODES_fmi2SetFMUstate MODE_ANY
#define MODES_fmi2FreeFMUstate MODE_ANY
#define MODES_fmi2SerializedFMUstateSize MODE_ANY
#define MODES_fmi2SerializeFMUstate MODE_ANY
#define MODES_fmi2DeSerializeFMUstate MODE_ANY

static inline const char *mode_name(int mode)
{
    switch (mode) {
    case MODE_INSTANTIATED: return "Instantiated";
    case MODE_INITIALIZATION: return "Initialization Mode";
    case MODE_STEP_COMPLETE: return "Step Complete";
    case MODE_TERMINATED: return "Terminated";
    case MODE_ERROR: return "Error";
    default: return "no mode";
    }
}

/* The mode of that name (as mode_name gives it), or 0. */
static inline int mode_of_name(const char *name)
{
    for (int mode = MODE_INSTANTIATED; mode <= MODE_ERROR; mode <<= 1)
        if (name != NULL && strcmp(name, mode_name(mode)) == 0)
            return mode;
    return 0;
}

/* Why a call is refused in `mode`: "not allowed in Terminated (allowed in: Step Complete,
 * Error)", and for a call with value references (nvr > 0) which: ": value reference 3"
 * (the first eight of more). */
static inline void mode_refusal(int mode, int allowed, const unsigned int *vr, size_t nvr,
                                char *out, size_t n)
{
    size_t used = 0;
#define PRHTS_APPEND(...)                                                                      \
    do {                                                                                       \
        int k_ = used < n ? snprintf(out + used, n - used, __VA_ARGS__) : 0;                   \
        used += k_ > 0 ? (size_t)k_ : 0;                                                       \
    } while (0)
    PRHTS_APPEND("not allowed in %s (allowed in:", mode_name(mode));
    const char *sep = " ";
    for (int m = MODE_INSTANTIATED; m <= MODE_ERROR; m <<= 1)
        if (allowed & m) {
            PRHTS_APPEND("%s%s", sep, mode_name(m));
            sep = ", ";
        }
    PRHTS_APPEND(")");
    if (vr != NULL && nvr > 0) {
        PRHTS_APPEND(": value reference%s", nvr > 1 ? "s" : "");
        for (size_t i = 0; i < nvr && i < 8; i++)
            PRHTS_APPEND("%s%u", i ? ", " : " ", vr[i]);
        if (nvr > 8)
            PRHTS_APPEND(", ...");
    }
#undef PRHTS_APPEND
}

/* The mode a state taken now records.  Before initialisation a state holds no integrated
 * state: Instantiated.  In Error (a failed step, which left the state as it was before
 * the step) it resumes as Step Complete. */
static inline int state_mode(int mode, int initialized)
{
    if (!initialized)
        return MODE_INSTANTIATED;
    return mode == MODE_ERROR ? MODE_STEP_COMPLETE : mode;
}

/* Whether a state (a deserialized one) may record `mode`. */
static inline int state_mode_valid(int mode)
{
    return mode == MODE_INSTANTIATED || mode == MODE_STEP_COMPLETE || mode == MODE_TERMINATED;
}

/* The mode after a state of `recorded` was restored into an instance in `mode`: the
 * state's own, except that a state of Instantiated (restored only into an instance not
 * yet initialised) leaves the mode as it was. */
static inline int restored_mode(int mode, int recorded)
{
    return recorded == MODE_INSTANTIATED ? mode : recorded;
}

/* How far a communication point may lie from the instance's time and still be taken as
 * it (slave.time_tolerance in Python says the same): `fraction` of max(|time|, step), a
 * host that counts t = n h rounding differently, and never more than half the step, so a
 * repeated or skipped step is an error at any t/h. */
static inline double time_tolerance(double fraction, double time, double step)
{
    double scale = fabs(time) > step ? fabs(time) : step;
    double tolerance = fraction * scale;
    return tolerance < 0.5 * step ? tolerance : 0.5 * step;
}

/* fmi2FreeFMUstate takes the address of the host's state variable.  fmusim 0.0.39 (the
 * Reference-FMUs' simulator) passes the state itself; a host's variable can never lie at
 * the address of one of the instance's live states, so that call is recognised by the
 * pointer's value alone, the state freed, and the fault said at warning level.  The call
 * returns fmi2OK: fmusim stops at any status above OK, and its FMU-state workflow would
 * fail on a state it did get right. */
#define STATE_NOT_ITS_ADDRESS                                                                  \
    "given a live FMU state itself instead of its address (a host fault, as in fmusim "       \
    "0.0.39); that state is freed"

/* The status inquiries: fmi2DoStep is synchronous, so only these exist; any other is
 * fmi2Discard (FMI 2.0: a status the slave cannot give), with these words in both layers. */
#define NO_CANCEL "no step is pending (fmi2DoStep is synchronous)"
#define NO_STATUS "no asynchronous step, no status to report"
#define ONLY_REAL_STATUS "only fmi2LastSuccessfulTime is reported"
#define NO_INTEGER_STATUS "no integer status to report"
#define ONLY_BOOLEAN_STATUS "only fmi2Terminated is reported"

/* The log categories of the model description (both variants declare these five):
 * fmi2SetDebugLogging refuses any other, in both layers with these words.  Warnings and
 * errors are always reported; messages of status OK only with logging on and, if
 * categories are given, "logAll" among them. */
static const char *const LOG_CATEGORIES[] = {"logStatusWarning", "logStatusDiscard",
                                             "logStatusError", "logStatusFatal", "logAll"};
#define LOG_CATEGORIES_LISTED                                                                  \
    "logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal, logAll"

/* Whether every one of the n categories is known; if not, *unknown is the first that is not. */
static inline int log_categories_known(const char *const categories[], size_t n,
                                       const char **unknown)
{
    for (size_t i = 0; i < n; i++) {
        int ok = 0;
        for (size_t k = 0; k < sizeof LOG_CATEGORIES / sizeof *LOG_CATEGORIES; k++)
            ok |= categories[i] != NULL && strcmp(categories[i], LOG_CATEGORIES[k]) == 0;
        if (!ok) {
            *unknown = categories[i] != NULL ? categories[i] : "(null)";
            return 0;
        }
    }
    return 1;
}

/* fmi2Instantiate's refusals, in both layers with these words (FMI 2.0: instanceName is
 * a non-empty string; the GUID is the model description's) */
#define NEEDS_A_NAME "the instance needs a name"
#define GUID_MISMATCH "GUID %s is not this FMU's %s (a model description of another build?)"
#define RESOURCES_OF_ANOTHER                                                                   \
    "the resource location %s is that of the FMU %s, not of this %s (the host's fault: the " \
    "folder the FMU was unpacked into, with /resources)"

/* x as Python's repr writes a float (the shortest digits that read back as x; positional
 * for exponents -4..15, with ".0" if integral), so that a value in a message reads the
 * same in both layers: the PythonFMU pair's messages are written by Python. */
static inline void repr_double(char *out, size_t n, double x)
{
    if (isnan(x) || isinf(x)) {
        snprintf(out, n, "%s", isnan(x) ? "nan" : x < 0 ? "-inf" : "inf");
        return;
    }
    char e[40];
    int digits = 1;
    for (;; digits++) { /* (17 digits always read back) */
        snprintf(e, sizeof e, "%.*e", digits - 1, x);
        if (digits == 17 || strtod(e, NULL) == x)
            break;
    }
    int exp10 = atoi(strchr(e, 'e') + 1);
    if (exp10 < -4 || exp10 >= 16) {
        snprintf(out, n, "%s", e);
        return;
    }
    int decimals = digits - 1 - exp10;
    snprintf(out, n, "%.*f%s", decimals > 0 ? decimals : 0, x, decimals > 0 ? "" : ".0");
}

/* fmi2SetRealInputDerivatives with more value references than the FMU has inputs (each
 * input's slope is set once), in both layers: nvr, the number of inputs */
#define MORE_THAN_THE_INPUTS "%zu value references, more than the %d inputs"

/* a state pointer that is none of the instance's live states, in both layers */
#define NOT_LIVE "not a live FMU state of this instance (NULL, freed or foreign)"
#define NO_SIZE_POINTER "NULL pointer to the size"

#endif
