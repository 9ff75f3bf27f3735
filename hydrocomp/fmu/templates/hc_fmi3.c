/*
 * FMI 3.0 API of a hydrocomp FMU: the fmi3* functions, thin wrappers of hc_instance.h.  The
 * functions of features the FMU does not have are in hc_fmi3_unsupported.c.
 */
#include "hc_instance.h"

#include <math.h>

#if HC_FMI_VERSION != 3
#error "this file is the FMI 3.0 API; export.py compiles it for FMI 3.0 FMUs only"
#endif

typedef struct {
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment environment;
} Report3;

static void report3(void *context, const char *message)
{
    Report3 *r = (Report3 *)context;
    if (r->logger != NULL) {
        r->logger(r->environment, fmi3Error, "logStatusError", message);
    }
}

static Instance *instantiate3(fmi3String name, int kind, fmi3String token, fmi3Boolean loggingOn,
                              fmi3InstanceEnvironment environment,
                              fmi3LogMessageCallback logger)
{
    Instance *c;
    Report3 r;
    r.logger = logger;
    r.environment = environment;
    c = hc_instantiate(name, kind, token, report3, &r);
    if (c != NULL) {
        c->logger = logger;
        c->environment = environment;
        c->logging_on = loggingOn;
    }
    return c;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    return (fmi3Status)hc_set_debug_logging((Instance *)instance, loggingOn, nCategories,
                                            categories);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
    return instantiate3(instanceName, KIND_ME, instantiationToken, loggingOn,
                        instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    Instance *c;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    c = instantiate3(instanceName, KIND_CS, instantiationToken, loggingOn, instanceEnvironment,
                     logMessage);
    if (c != NULL) {
        c->event_mode_used = eventModeUsed;
    }
    return c;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    Report3 r;
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    r.logger = logMessage;
    r.environment = instanceEnvironment;
    report3(&r, "this FMU does not provide scheduled execution");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { hc_free_instance((Instance *)instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance *c = (Instance *)instance;
    int status;
    (void)stopTimeDefined;
    (void)stopTime;
    status = hc_enter_initialization(c, "fmi3EnterInitializationMode", toleranceDefined, tolerance,
                                     startTime);
    if (status == ST_OK) {
        c->v.mode = MODE_INIT;
    }
    return (fmi3Status)status;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    return (fmi3Status)hc_exit_initialization((Instance *)instance, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    Instance *c = (Instance *)instance;
    if (c != NULL && hc_valid(c) && c->kind == KIND_CS) {
        CHECK(c, "fmi3EnterEventMode", M_STEP);
        if (!c->event_mode_used) {
            return (fmi3Status)hc_fail(c, "fmi3EnterEventMode: the instance was created with "
                                          "eventModeUsed = false");
        }
    } else if (hc_check_me(c, "fmi3EnterEventMode", M_EVENT | M_CONT) != ST_OK) {
        return fmi3Error;
    }
    c->v.mode = MODE_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    return (fmi3Status)hc_terminate((Instance *)instance, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) { return (fmi3Status)hc_reset((Instance *)instance); }

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    Instance *c = (Instance *)instance;
    CHECK(c, "fmi3GetFloat64", M_GET);
    if (nValues != nValueReferences) {
        return (fmi3Status)hc_fail(c, "fmi3GetFloat64: %lu values for %lu scalar variables",
                                   (unsigned long)nValues, (unsigned long)nValueReferences);
    }
    return (fmi3Status)hc_get_reals(c, "fmi3GetFloat64", valueReferences, nValueReferences,
                                    values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    Instance *c = (Instance *)instance;
    CHECK(c, "fmi3SetFloat64", M_SET);
    if (nValues != nValueReferences) {
        return (fmi3Status)hc_fail(c, "fmi3SetFloat64: %lu values for %lu scalar variables",
                                   (unsigned long)nValues, (unsigned long)nValueReferences);
    }
    return (fmi3Status)hc_set_reals(c, "fmi3SetFloat64", valueReferences, nValueReferences,
                                    values);
}

/* position of the dependency list of `vr` in hc_dependency_start, or -1 */
static int dependency_row(unsigned vr)
{
    if (IN_DX(vr)) {
        return (int)(vr - VR_DX);
    }
    if (IN_Y(vr)) {
        return (int)(HC_NX + vr - VR_Y);
    }
    return -1;
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    Instance *c = (Instance *)instance;
    int row = dependency_row(valueReference);
    CHECK(c, "fmi3GetNumberOfVariableDependencies", M_ANY & ~M_INST);
    if (row < 0 || nDependencies == NULL) {
        return (fmi3Status)hc_fail(c, "fmi3GetNumberOfVariableDependencies: %u is neither a state "
                                      "derivative nor an output", valueReference);
    }
    *nDependencies = (size_t)(hc_dependency_start[row + 1] - hc_dependency_start[row]);
    return fmi3OK;
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    Instance *c = (Instance *)instance;
    int row = dependency_row(dependent);
    size_t k, first;
    CHECK(c, "fmi3GetVariableDependencies", M_ANY & ~M_INST);
    if (row < 0) {
        return (fmi3Status)hc_fail(c, "fmi3GetVariableDependencies: %u is neither a state "
                                      "derivative nor an output", dependent);
    }
    first = (size_t)hc_dependency_start[row];
    if (nDependencies != (size_t)hc_dependency_start[row + 1] - first) {
        return (fmi3Status)hc_fail(c, "fmi3GetVariableDependencies: %s has %lu dependencies, "
                                      "not %lu", hc_names[dependent],
                                   (unsigned long)(hc_dependency_start[row + 1] - first),
                                   (unsigned long)nDependencies);
    }
    if (nDependencies > 0 && (elementIndicesOfDependent == NULL || independents == NULL ||
                              elementIndicesOfIndependents == NULL || dependencyKinds == NULL)) {
        return (fmi3Status)hc_fail(c, "fmi3GetVariableDependencies: null argument");
    }
    for (k = 0; k < nDependencies; k++) {
        elementIndicesOfDependent[k] = 0;
        independents[k] = hc_dependency_vr[first + k];
        elementIndicesOfIndependents[k] = 0;
        dependencyKinds[k] = fmi3Dependent;
    }
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return (fmi3Status)hc_get_state((Instance *)instance, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    return (fmi3Status)hc_set_state((Instance *)instance, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return (fmi3Status)hc_free_state((Instance *)instance, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size)
{
    Instance *c = (Instance *)instance;
    (void)FMUState;
    CHECK(c, "fmi3SerializedFMUStateSize", M_ANY);
    if (size == NULL) {
        return (fmi3Status)hc_fail(c, "fmi3SerializedFMUStateSize: null argument");
    }
    *size = sizeof(Values);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    return (fmi3Status)hc_serialize_state((Instance *)instance, "fmi3SerializeFMUState", FMUState,
                                          serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    return (fmi3Status)hc_deserialize_state((Instance *)instance, "fmi3DeserializeFMUState",
                                            serializedState, size, FMUState);
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    Instance *c = (Instance *)instance;
    CHECK(c, "fmi3GetDirectionalDerivative", M_ANY);
    if (nSeed != nKnowns || nSensitivity != nUnknowns) {
        return (fmi3Status)hc_fail(c, "fmi3GetDirectionalDerivative: %lu seeds for %lu knowns, "
                                      "%lu sensitivities for %lu unknowns",
                                   (unsigned long)nSeed, (unsigned long)nKnowns,
                                   (unsigned long)nSensitivity, (unsigned long)nUnknowns);
    }
    return (fmi3Status)hc_directional_derivative(c, "fmi3GetDirectionalDerivative", unknowns,
                                                 nUnknowns, knowns, nKnowns, seed, sensitivity);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    Instance *c = (Instance *)instance;
    CHECK(c, "fmi3EvaluateDiscreteStates", M_EVENT | M_CONT | M_STEP);
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    Instance *c = (Instance *)instance;
    CHECK(c, "fmi3UpdateDiscreteStates", M_EVENT);
    if (discreteStatesNeedUpdate == NULL || terminateSimulation == NULL ||
        nominalsOfContinuousStatesChanged == NULL || valuesOfContinuousStatesChanged == NULL ||
        nextEventTimeDefined == NULL || nextEventTime == NULL) {
        return (fmi3Status)hc_fail(c, "fmi3UpdateDiscreteStates: null argument");
    }
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = fmi3False;
    *nextEventTime = hc_next_breakpoint(c->v.time);
    *nextEventTimeDefined = isfinite(*nextEventTime) ? fmi3True : fmi3False;
    if (!*nextEventTimeDefined) {
        *nextEventTime = 0.0;
    }
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    Instance *c = (Instance *)instance;
    if (hc_check_me(c, "fmi3EnterContinuousTimeMode", M_EVENT) != ST_OK) {
        return fmi3Error;
    }
    c->v.mode = MODE_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    Instance *c = (Instance *)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (hc_check_me(c, "fmi3CompletedIntegratorStep", M_CONT) != ST_OK) {
        return fmi3Error;
    }
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        return (fmi3Status)hc_fail(c, "fmi3CompletedIntegratorStep: null argument");
    }
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    return (fmi3Status)hc_set_time((Instance *)instance, "fmi3SetTime", time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    return (fmi3Status)hc_set_states((Instance *)instance, "fmi3SetContinuousStates",
                                     continuousStates, nContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    return (fmi3Status)hc_get_derivatives((Instance *)instance,
                                          "fmi3GetContinuousStateDerivatives", derivatives,
                                          nContinuousStates);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    (void)eventIndicators;
    return (fmi3Status)hc_get_event_indicators((Instance *)instance, "fmi3GetEventIndicators",
                                               nEventIndicators);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    return (fmi3Status)hc_get_states((Instance *)instance, "fmi3GetContinuousStates",
                                     continuousStates, nContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    return (fmi3Status)hc_get_nominals((Instance *)instance, "fmi3GetNominalsOfContinuousStates",
                                       nominals, nContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    Instance *c = (Instance *)instance;
    CHECK(c, "fmi3GetNumberOfEventIndicators", M_ANY);
    if (nEventIndicators == NULL) {
        return (fmi3Status)hc_fail(c, "fmi3GetNumberOfEventIndicators: null argument");
    }
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    Instance *c = (Instance *)instance;
    CHECK(c, "fmi3GetNumberOfContinuousStates", M_ANY);
    if (nContinuousStates == NULL) {
        return (fmi3Status)hc_fail(c, "fmi3GetNumberOfContinuousStates: null argument");
    }
    *nContinuousStates = HC_NX;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    Instance *c = (Instance *)instance;
    CHECK(c, "fmi3EnterStepMode", M_EVENT);
    if (c->kind != KIND_CS) {
        return (fmi3Status)hc_fail(c, "fmi3EnterStepMode is a co-simulation function; this is a "
                                      "model exchange instance");
    }
    c->v.mode = MODE_STEP;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Instance *c = (Instance *)instance;
    int status;
    (void)noSetFMUStatePriorToCurrentPoint;
    status = hc_do_step(c, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded != NULL) {
        *eventHandlingNeeded = fmi3False;
    }
    if (terminateSimulation != NULL) {
        *terminateSimulation = fmi3False;
    }
    if (earlyReturn != NULL) {
        *earlyReturn = fmi3False;
    }
    if (lastSuccessfulTime != NULL && hc_valid(c)) {
        *lastSuccessfulTime = c->v.time;
    }
    return (fmi3Status)status;
}
