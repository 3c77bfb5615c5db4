/*
 * fmu_fmi3.c: the FMI 3.0 Co-Simulation API over fmu_instance.c. Every function of
 * fmi3Functions.h is exported; those of Model Exchange, Scheduled Execution, event mode, clocks,
 * FMU states and derivatives are refused with fmi3Error and a logged reason.
 */
#include <stdlib.h>

#include "fmi3Functions.h"
#include "fmu_instance.h"

typedef struct {
  FmuInstance core; /* first: the instance pointer is also an FmuInstance* */
  fmi3InstanceEnvironment environment;
  fmi3LogMessageCallback log_message;
} Fmi3Instance;

#define INSTANCE(c) ((FmuInstance*)(c))
#define CHECK(c)                  \
  do {                            \
    if (!(c)) return fmi3Error;   \
  } while (0)
#define UNSUPPORTED(c, fn, why) \
  do {                          \
    CHECK(c);                   \
    return (fmi3Status)fmu_unsupported(INSTANCE(c), fn, why); \
  } while (0)

static void logger3(void* env, const char* instance_name, FmuStatus status, const char* category, const char* message) {
  Fmi3Instance* w = (Fmi3Instance*)env;
  (void)instance_name;
  if (w->log_message) w->log_message(w->environment, (fmi3Status)status, category, message);
}

static void* zalloc(size_t size) { return calloc(1, size); }

const char* fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
  (void)nCategories;
  (void)categories;
  CHECK(instance);
  INSTANCE(instance)->logging_on = loggingOn ? 1 : 0;
  return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
  (void)instanceName;
  (void)instantiationToken;
  (void)resourcePath;
  (void)visible;
  (void)loggingOn;
  if (logMessage)
    logMessage(instanceEnvironment, fmi3Error, "logStatusError",
               "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only");
  return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
  Fmi3Instance* w;
  (void)resourcePath;
  (void)visible;
  (void)earlyReturnAllowed; /* never returns early: nothing to allow */
  (void)requiredIntermediateVariables;
  (void)nRequiredIntermediateVariables;
  (void)intermediateUpdate;
  if (eventModeUsed) {
    if (logMessage)
      logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                 "fmi3InstantiateCoSimulation: eventModeUsed refused: this FMU has no event mode "
                 "(hasEventMode=\"false\")");
    return NULL;
  }
  w = (Fmi3Instance*)zalloc(sizeof(Fmi3Instance));
  if (!w) {
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: out of memory");
    return NULL;
  }
  w->environment = instanceEnvironment;
  w->log_message = logMessage;
  if (fmu_setup(&w->core, instanceName, instantiationToken, logger3, w, loggingOn ? 1 : 0,
                "fmi3InstantiateCoSimulation") != FMU_OK) {
    free(w);
    return NULL;
  }
  return w;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
  (void)instanceName;
  (void)instantiationToken;
  (void)resourcePath;
  (void)visible;
  (void)loggingOn;
  (void)clockUpdate;
  (void)lockPreemption;
  (void)unlockPreemption;
  if (logMessage)
    logMessage(instanceEnvironment, fmi3Error, "logStatusError",
               "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only");
  return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
  Fmi3Instance* w = (Fmi3Instance*)instance;
  if (!w) return;
  fmu_release(&w->core);
  free(w);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
  (void)toleranceDefined;
  (void)tolerance;
  (void)stopTimeDefined;
  (void)stopTime;
  CHECK(instance);
  return (fmi3Status)fmu_enter_initialization(INSTANCE(instance), startTime, "fmi3EnterInitializationMode");
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
  CHECK(instance);
  return (fmi3Status)fmu_exit_initialization(INSTANCE(instance), "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
  UNSUPPORTED(instance, "fmi3EnterEventMode", "hasEventMode=\"false\"");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
  CHECK(instance);
  return (fmi3Status)fmu_terminate(INSTANCE(instance), "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
  CHECK(instance);
  return (fmi3Status)fmu_reset(INSTANCE(instance), "fmi3Reset");
}

static fmi3Status check_n(FmuInstance* inst, size_t nvr, size_t nvalues, const char* fn) {
  if (nvr == nvalues) return fmi3OK;
  return (fmi3Status)fmu_fail(inst, FMU_ERROR, fn, "nValues %zu must equal nValueReferences %zu (scalar variables)",
                              nvalues, nvr);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
  CHECK(instance);
  if (check_n(INSTANCE(instance), nValueReferences, nValues, "fmi3GetFloat64") != fmi3OK) return fmi3Error;
  return (fmi3Status)fmu_get_real(INSTANCE(instance), valueReferences, nValueReferences, values, "fmi3GetFloat64");
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
  CHECK(instance);
  if (check_n(INSTANCE(instance), nValueReferences, nValues, "fmi3SetFloat64") != fmi3OK) return fmi3Error;
  return (fmi3Status)fmu_set_real(INSTANCE(instance), valueReferences, nValueReferences, values, "fmi3SetFloat64");
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
  CHECK(instance);
  if (check_n(INSTANCE(instance), nValueReferences, nValues, "fmi3GetInt32") != fmi3OK) return fmi3Error;
  return (fmi3Status)fmu_get_integer(INSTANCE(instance), valueReferences, nValueReferences, values, "fmi3GetInt32");
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
  (void)values;
  CHECK(instance);
  if (check_n(INSTANCE(instance), nValueReferences, nValues, "fmi3SetInt32") != fmi3OK) return fmi3Error;
  return (fmi3Status)fmu_set_integer(INSTANCE(instance), valueReferences, nValueReferences, "fmi3SetInt32");
}

/* The types this FMU has no variables of: an empty call is fine, anything else is an error. */
#define NO_VARIABLES(FN, NAME, CONST, T)                                                                         \
  fmi3Status FN(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,      \
                CONST T values[], size_t nValues) {                                                              \
    (void)valueReferences;                                                                                       \
    (void)values;                                                                                                \
    (void)nValues;                                                                                               \
    CHECK(instance);                                                                                             \
    if (nValueReferences == 0) return fmi3OK;                                                                    \
    return (fmi3Status)fmu_fail(INSTANCE(instance), FMU_ERROR, NAME, "this FMU has no " #T " variables");        \
  }
#define NOTHING
NO_VARIABLES(fmi3GetFloat32, "fmi3GetFloat32", NOTHING, fmi3Float32)
NO_VARIABLES(fmi3GetInt8, "fmi3GetInt8", NOTHING, fmi3Int8)
NO_VARIABLES(fmi3GetUInt8, "fmi3GetUInt8", NOTHING, fmi3UInt8)
NO_VARIABLES(fmi3GetInt16, "fmi3GetInt16", NOTHING, fmi3Int16)
NO_VARIABLES(fmi3GetUInt16, "fmi3GetUInt16", NOTHING, fmi3UInt16)
NO_VARIABLES(fmi3GetUInt32, "fmi3GetUInt32", NOTHING, fmi3UInt32)
NO_VARIABLES(fmi3GetInt64, "fmi3GetInt64", NOTHING, fmi3Int64)
NO_VARIABLES(fmi3GetUInt64, "fmi3GetUInt64", NOTHING, fmi3UInt64)
NO_VARIABLES(fmi3GetBoolean, "fmi3GetBoolean", NOTHING, fmi3Boolean)
NO_VARIABLES(fmi3GetString, "fmi3GetString", NOTHING, fmi3String)
NO_VARIABLES(fmi3SetFloat32, "fmi3SetFloat32", const, fmi3Float32)
NO_VARIABLES(fmi3SetInt8, "fmi3SetInt8", const, fmi3Int8)
NO_VARIABLES(fmi3SetUInt8, "fmi3SetUInt8", const, fmi3UInt8)
NO_VARIABLES(fmi3SetInt16, "fmi3SetInt16", const, fmi3Int16)
NO_VARIABLES(fmi3SetUInt16, "fmi3SetUInt16", const, fmi3UInt16)
NO_VARIABLES(fmi3SetUInt32, "fmi3SetUInt32", const, fmi3UInt32)
NO_VARIABLES(fmi3SetInt64, "fmi3SetInt64", const, fmi3Int64)
NO_VARIABLES(fmi3SetUInt64, "fmi3SetUInt64", const, fmi3UInt64)
NO_VARIABLES(fmi3SetBoolean, "fmi3SetBoolean", const, fmi3Boolean)
NO_VARIABLES(fmi3SetString, "fmi3SetString", const, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
  (void)valueReferences;
  (void)valueSizes;
  (void)values;
  (void)nValues;
  CHECK(instance);
  if (nValueReferences == 0) return fmi3OK;
  return (fmi3Status)fmu_fail(INSTANCE(instance), FMU_ERROR, "fmi3GetBinary", "this FMU has no Binary variables");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
  (void)valueReferences;
  (void)valueSizes;
  (void)values;
  (void)nValues;
  CHECK(instance);
  if (nValueReferences == 0) return fmi3OK;
  return (fmi3Status)fmu_fail(INSTANCE(instance), FMU_ERROR, "fmi3SetBinary", "this FMU has no Binary variables");
}

#define NO_CLOCKS "this FMU has no clocks"

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)values;
  UNSUPPORTED(instance, "fmi3GetClock", NO_CLOCKS);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)values;
  UNSUPPORTED(instance, "fmi3SetClock", NO_CLOCKS);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t* nDependencies) {
  (void)valueReference;
  (void)nDependencies;
  UNSUPPORTED(instance, "fmi3GetNumberOfVariableDependencies", "providesPerElementDependencies=\"false\"");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
  (void)dependent;
  (void)elementIndicesOfDependent;
  (void)independents;
  (void)elementIndicesOfIndependents;
  (void)dependencyKinds;
  (void)nDependencies;
  UNSUPPORTED(instance, "fmi3GetVariableDependencies", "providesPerElementDependencies=\"false\"");
}

#define NO_STATE "canGetAndSetFMUState=\"false\""

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
  (void)FMUState;
  UNSUPPORTED(instance, "fmi3GetFMUState", NO_STATE);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
  (void)FMUState;
  UNSUPPORTED(instance, "fmi3SetFMUState", NO_STATE);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
  (void)FMUState;
  UNSUPPORTED(instance, "fmi3FreeFMUState", NO_STATE);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t* size) {
  (void)FMUState;
  (void)size;
  UNSUPPORTED(instance, "fmi3SerializedFMUStateSize", NO_STATE);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
  (void)FMUState;
  (void)serializedState;
  (void)size;
  UNSUPPORTED(instance, "fmi3SerializeFMUState", NO_STATE);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState* FMUState) {
  (void)serializedState;
  (void)size;
  (void)FMUState;
  UNSUPPORTED(instance, "fmi3DeserializeFMUState", NO_STATE);
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)unknowns;
  (void)nUnknowns;
  (void)knowns;
  (void)nKnowns;
  (void)seed;
  (void)nSeed;
  (void)sensitivity;
  (void)nSensitivity;
  UNSUPPORTED(instance, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives=\"false\"");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)unknowns;
  (void)nUnknowns;
  (void)knowns;
  (void)nKnowns;
  (void)seed;
  (void)nSeed;
  (void)sensitivity;
  (void)nSensitivity;
  UNSUPPORTED(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives=\"false\"");
}

#define NO_STRUCTURAL "this FMU has no structural parameters"

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
  UNSUPPORTED(instance, "fmi3EnterConfigurationMode", NO_STRUCTURAL);
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
  UNSUPPORTED(instance, "fmi3ExitConfigurationMode", NO_STRUCTURAL);
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)intervals;
  (void)qualifiers;
  UNSUPPORTED(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)counters;
  (void)resolutions;
  (void)qualifiers;
  UNSUPPORTED(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)shifts;
  UNSUPPORTED(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)counters;
  (void)resolutions;
  UNSUPPORTED(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)intervals;
  UNSUPPORTED(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)counters;
  (void)resolutions;
  UNSUPPORTED(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)shifts;
  UNSUPPORTED(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)counters;
  (void)resolutions;
  UNSUPPORTED(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
  UNSUPPORTED(instance, "fmi3EvaluateDiscreteStates", "hasEventMode=\"false\"");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
                                    fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged,
                                    fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined,
                                    fmi3Float64* nextEventTime) {
  (void)discreteStatesNeedUpdate;
  (void)terminateSimulation;
  (void)nominalsOfContinuousStatesChanged;
  (void)valuesOfContinuousStatesChanged;
  (void)nextEventTimeDefined;
  (void)nextEventTime;
  UNSUPPORTED(instance, "fmi3UpdateDiscreteStates", "hasEventMode=\"false\"");
}

#define NOT_ME "Co-Simulation only, no Model Exchange"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
  UNSUPPORTED(instance, "fmi3EnterContinuousTimeMode", NOT_ME);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation) {
  (void)noSetFMUStatePriorToCurrentPoint;
  (void)enterEventMode;
  (void)terminateSimulation;
  UNSUPPORTED(instance, "fmi3CompletedIntegratorStep", NOT_ME);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
  (void)time;
  UNSUPPORTED(instance, "fmi3SetTime", NOT_ME);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
  (void)continuousStates;
  (void)nContinuousStates;
  UNSUPPORTED(instance, "fmi3SetContinuousStates", NOT_ME);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
  (void)derivatives;
  (void)nContinuousStates;
  UNSUPPORTED(instance, "fmi3GetContinuousStateDerivatives", NOT_ME);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
  (void)eventIndicators;
  (void)nEventIndicators;
  UNSUPPORTED(instance, "fmi3GetEventIndicators", NOT_ME);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
  (void)continuousStates;
  (void)nContinuousStates;
  UNSUPPORTED(instance, "fmi3GetContinuousStates", NOT_ME);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
  (void)nominals;
  (void)nContinuousStates;
  UNSUPPORTED(instance, "fmi3GetNominalsOfContinuousStates", NOT_ME);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) {
  (void)nEventIndicators;
  UNSUPPORTED(instance, "fmi3GetNumberOfEventIndicators", NOT_ME);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates) {
  (void)nContinuousStates;
  UNSUPPORTED(instance, "fmi3GetNumberOfContinuousStates", NOT_ME);
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
  UNSUPPORTED(instance, "fmi3EnterStepMode", "hasEventMode=\"false\": fmi3ExitInitializationMode enters step mode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
  (void)valueReferences;
  (void)nValueReferences;
  (void)orders;
  (void)values;
  (void)nValues;
  UNSUPPORTED(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder=0");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* eventHandlingNeeded,
                      fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn, fmi3Float64* lastSuccessfulTime) {
  double reached = 0.0;
  fmi3Status status;
  (void)noSetFMUStatePriorToCurrentPoint;
  CHECK(instance);
  if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
    return (fmi3Status)fmu_fail(INSTANCE(instance), FMU_ERROR, "fmi3DoStep", "the output arguments must not be NULL");
  status = (fmi3Status)fmu_do_step(INSTANCE(instance), currentCommunicationPoint, communicationStepSize, &reached,
                                   "fmi3DoStep");
  *eventHandlingNeeded = fmi3False;
  *terminateSimulation = fmi3False;
  *earlyReturn = fmi3False;
  *lastSuccessfulTime = reached;
  return status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
  (void)clockReference;
  (void)activationTime;
  UNSUPPORTED(instance, "fmi3ActivateModelPartition", "Co-Simulation only, no Scheduled Execution");
}
