/*
 * FMI 2.0 API of a hydrocomp FMU: the fmi2* functions, thin wrappers of hc_instance.h.
 */
#include "hc_instance.h"

#include <math.h>

#if HC_FMI_VERSION != 2
#error "this file is the FMI 2.0 API; export.py compiles it for FMI 2.0 FMUs only"
#endif

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    const char *name;
} Report2;

static void report2(void *context, const char *message)
{
    Report2 *r = (Report2 *)context;
    if (r->logger != NULL) {
        r->logger(r->environment, r->name, fmi2Error, "logStatusError", message);
    }
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    return (fmi2Status)hc_set_debug_logging((Instance *)c, loggingOn, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Instance *c;
    Report2 r;
    (void)fmuResourceLocation;
    (void)visible;
    r.logger = functions != NULL ? functions->logger : NULL;
    r.environment = functions != NULL ? functions->componentEnvironment : NULL;
    r.name = instanceName != NULL ? instanceName : "";
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        report2(&r, "fmi2Instantiate: unknown FMU type");
        return NULL;
    }
    c = hc_instantiate(instanceName, fmuType == fmi2ModelExchange ? KIND_ME : KIND_CS, fmuGUID,
                       report2, &r);
    if (c == NULL) {
        return NULL;
    }
    c->logger = r.logger;
    c->environment = r.environment;
    c->logging_on = loggingOn;
    return c;
}

void fmi2FreeInstance(fmi2Component c) { hc_free_instance((Instance *)c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *i = (Instance *)c;
    (void)stopTimeDefined;
    (void)stopTime;
    return (fmi2Status)hc_enter_initialization(i, "fmi2SetupExperiment", toleranceDefined,
                                               tolerance, startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *i = (Instance *)c;
    CHECK(i, "fmi2EnterInitializationMode", M_INST);
    i->v.mode = MODE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return (fmi2Status)hc_exit_initialization((Instance *)c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    return (fmi2Status)hc_terminate((Instance *)c, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)hc_reset((Instance *)c); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    /* the FMI 2.0 state tables (sections 3.2.3 and 4.2.4) allow fmi2GetReal from
     * Initialization Mode on, not in Instantiated */
    CHECK((Instance *)c, "fmi2GetReal", M_GET & ~M_INST);
    return (fmi2Status)hc_get_reals((Instance *)c, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    (void)vr;
    (void)value;
    return (fmi2Status)hc_no_variables((Instance *)c, "fmi2GetInteger", nvr, "Integer");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    return (fmi2Status)hc_no_variables((Instance *)c, "fmi2GetBoolean", nvr, "Boolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)vr;
    (void)value;
    return (fmi2Status)hc_no_variables((Instance *)c, "fmi2GetString", nvr, "String");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    return (fmi2Status)hc_set_reals((Instance *)c, "fmi2SetReal", vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)vr;
    (void)value;
    return (fmi2Status)hc_no_variables((Instance *)c, "fmi2SetInteger", nvr, "Integer");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    return (fmi2Status)hc_no_variables((Instance *)c, "fmi2SetBoolean", nvr, "Boolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)vr;
    (void)value;
    return (fmi2Status)hc_no_variables((Instance *)c, "fmi2SetString", nvr, "String");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    return (fmi2Status)hc_get_state((Instance *)c, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    return (fmi2Status)hc_set_state((Instance *)c, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    return (fmi2Status)hc_free_state((Instance *)c, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *i = (Instance *)c;
    (void)FMUstate;
    CHECK(i, "fmi2SerializedFMUstateSize", M_ANY);
    if (size == NULL) {
        return (fmi2Status)hc_fail(i, "fmi2SerializedFMUstateSize: null argument");
    }
    *size = sizeof(Values);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serialized[],
                                 size_t size)
{
    return (fmi2Status)hc_serialize_state((Instance *)c, "fmi2SerializeFMUstate", FMUstate,
                                          (unsigned char *)serialized, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serialized[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    return (fmi2Status)hc_deserialize_state((Instance *)c, "fmi2DeSerializeFMUstate",
                                            (const unsigned char *)serialized, size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    return (fmi2Status)hc_directional_derivative((Instance *)c, "fmi2GetDirectionalDerivative",
                                                 vUnknown_ref, nUnknown, vKnown_ref, nKnown,
                                                 dvKnown, dvUnknown);
}

/* ---- model exchange */

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    Instance *i = (Instance *)c;
    if (hc_check_me(i, "fmi2EnterEventMode", M_EVENT | M_CONT) != ST_OK) {
        return fmi2Error;
    }
    i->v.mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    Instance *i = (Instance *)c;
    if (hc_check_me(i, "fmi2NewDiscreteStates", M_EVENT) != ST_OK) {
        return fmi2Error;
    }
    if (eventInfo == NULL) {
        return (fmi2Status)hc_fail(i, "fmi2NewDiscreteStates: null argument");
    }
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTime = hc_next_breakpoint(i->v.time);
    eventInfo->nextEventTimeDefined = isfinite(eventInfo->nextEventTime) ? fmi2True : fmi2False;
    if (!eventInfo->nextEventTimeDefined) {
        eventInfo->nextEventTime = 0.0;
    }
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    Instance *i = (Instance *)c;
    if (hc_check_me(i, "fmi2EnterContinuousTimeMode", M_EVENT) != ST_OK) {
        return fmi2Error;
    }
    i->v.mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    Instance *i = (Instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (hc_check_me(i, "fmi2CompletedIntegratorStep", M_CONT) != ST_OK) {
        return fmi2Error;
    }
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        return (fmi2Status)hc_fail(i, "fmi2CompletedIntegratorStep: null argument");
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    return (fmi2Status)hc_set_time((Instance *)c, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    return (fmi2Status)hc_set_states((Instance *)c, "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    return (fmi2Status)hc_get_derivatives((Instance *)c, "fmi2GetDerivatives", derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    (void)eventIndicators;
    return (fmi2Status)hc_get_event_indicators((Instance *)c, "fmi2GetEventIndicators", ni);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    return (fmi2Status)hc_get_states((Instance *)c, "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    return (fmi2Status)hc_get_nominals((Instance *)c, "fmi2GetNominalsOfContinuousStates",
                                       x_nominal, nx);
}

/* ---- co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return (fmi2Status)hc_not_supported((Instance *)c, "fmi2SetRealInputDerivatives "
                                                       "(canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return (fmi2Status)hc_not_supported((Instance *)c, "fmi2GetRealOutputDerivatives "
                                                       "(maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)hc_do_step((Instance *)c, "fmi2DoStep", currentCommunicationPoint,
                                  communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return (fmi2Status)hc_not_supported((Instance *)c, "fmi2CancelStep (steps are synchronous)");
}

static fmi2Status no_status(fmi2Component c, const char *function)
{
    Instance *i = (Instance *)c;
    CHECK(i, function, M_ANY);
    hc_log(i, ST_DISCARD, CAT_WARNING, "%s: steps are synchronous, there is no pending "
                                            "status", function);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *i = (Instance *)c;
    CHECK(i, "fmi2GetRealStatus", M_ANY);
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = i->v.time;
        return fmi2OK;
    }
    return no_status(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *i = (Instance *)c;
    CHECK(i, "fmi2GetBooleanStatus", M_ANY);
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False;
        return fmi2OK;
    }
    return no_status(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStringStatus");
}
