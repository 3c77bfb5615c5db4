/*
 * fmu_fmi2.c: the FMI 2.0 Co-Simulation API over fmu_instance.c. Every function of
 * fmi2Functions.h is exported; those of Model Exchange, FMU states, directional derivatives and
 * asynchronous steps are refused with fmi2Error and a logged reason.
 */

#include "fmi2Functions.h"
#include "fmu_instance.h"

typedef struct {
  FmuInstance core; /* first: the component pointer is also an FmuInstance* */
  fmi2CallbackFunctions callbacks;
} Fmi2Instance;

#define INSTANCE(c) ((FmuInstance*)(c))
#define CHECK(c)                  \
  do {                            \
    if (!(c)) return fmi2Error;   \
  } while (0)

static void logger2(void* env, const char* instance_name, FmuStatus status, const char* category, const char* message) {
  Fmi2Instance* w = (Fmi2Instance*)env;
  if (w->callbacks.logger)
    w->callbacks.logger(w->callbacks.componentEnvironment, instance_name, (fmi2Status)status, category, "%s", message);
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
  (void)nCategories;
  (void)categories;
  CHECK(c);
  INSTANCE(c)->logging_on = loggingOn ? 1 : 0;
  return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
  Fmi2Instance* w;
  (void)fmuResourceLocation;
  (void)visible;
  if (!functions || !functions->allocateMemory || !functions->freeMemory) {
    if (functions && functions->logger)
      functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError", "%s",
                        "fmi2Instantiate: allocateMemory and freeMemory callbacks are required");
    return NULL;
  }
  if (fmuType != fmi2CoSimulation) {
    if (functions->logger)
      functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError", "%s",
                        "fmi2Instantiate: this FMU supports Co-Simulation only");
    return NULL;
  }
  w = (Fmi2Instance*)functions->allocateMemory(1, sizeof(Fmi2Instance));
  if (!w) {
    if (functions->logger)
      functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError", "%s",
                        "fmi2Instantiate: out of memory");
    return NULL;
  }
  w->callbacks = *functions;
  if (fmu_setup(&w->core, instanceName, fmuGUID, logger2, w, loggingOn ? 1 : 0, "fmi2Instantiate") != FMU_OK) {
    w->callbacks.freeMemory(w);
    return NULL;
  }
  return w;
}

void fmi2FreeInstance(fmi2Component c) {
  Fmi2Instance* w = (Fmi2Instance*)c;
  if (!w) return;
  fmu_release(&w->core);
  w->callbacks.freeMemory(w);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
  FmuInstance* inst = INSTANCE(c);
  (void)toleranceDefined;
  (void)tolerance;
  (void)stopTimeDefined;
  (void)stopTime;
  CHECK(c);
  if (!fmu_allowed(inst, "fmi2SetupExperiment", FMU_PHASE_INSTANTIATED)) return fmi2Error;
  inst->start_time = startTime;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  CHECK(c);
  return (fmi2Status)fmu_enter_initialization(INSTANCE(c), INSTANCE(c)->start_time, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  CHECK(c);
  return (fmi2Status)fmu_exit_initialization(INSTANCE(c), "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
  CHECK(c);
  return (fmi2Status)fmu_terminate(INSTANCE(c), "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
  CHECK(c);
  return (fmi2Status)fmu_reset(INSTANCE(c), "fmi2Reset");
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
  CHECK(c);
  return (fmi2Status)fmu_get_real(INSTANCE(c), vr, nvr, value, "fmi2GetReal");
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
  CHECK(c);
  return (fmi2Status)fmu_get_integer(INSTANCE(c), vr, nvr, value, "fmi2GetInteger");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
  (void)vr;
  (void)value;
  CHECK(c);
  if (nvr == 0) return fmi2OK;
  return (fmi2Status)fmu_fail(INSTANCE(c), FMU_ERROR, "fmi2GetBoolean", "this FMU has no Boolean variables");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
  (void)vr;
  (void)value;
  CHECK(c);
  if (nvr == 0) return fmi2OK;
  return (fmi2Status)fmu_fail(INSTANCE(c), FMU_ERROR, "fmi2GetString", "this FMU has no String variables");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
  CHECK(c);
  return (fmi2Status)fmu_set_real(INSTANCE(c), vr, nvr, value, "fmi2SetReal");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
  (void)value;
  CHECK(c);
  return (fmi2Status)fmu_set_integer(INSTANCE(c), vr, nvr, "fmi2SetInteger");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
  (void)vr;
  (void)value;
  CHECK(c);
  if (nvr == 0) return fmi2OK;
  return (fmi2Status)fmu_fail(INSTANCE(c), FMU_ERROR, "fmi2SetBoolean", "this FMU has no Boolean variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
  (void)vr;
  (void)value;
  CHECK(c);
  if (nvr == 0) return fmi2OK;
  return (fmi2Status)fmu_fail(INSTANCE(c), FMU_ERROR, "fmi2SetString", "this FMU has no String variables");
}

#define NO_STATE "canGetAndSetFMUstate=\"false\""

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
  (void)FMUstate;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetFMUstate", NO_STATE);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
  (void)FMUstate;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2SetFMUstate", NO_STATE);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
  (void)FMUstate;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2FreeFMUstate", NO_STATE);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) {
  (void)FMUstate;
  (void)size;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2SerializedFMUstateSize", NO_STATE);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
  (void)FMUstate;
  (void)serializedState;
  (void)size;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2SerializeFMUstate", NO_STATE);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate* FMUstate) {
  (void)serializedState;
  (void)size;
  (void)FMUstate;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2DeSerializeFMUstate", NO_STATE);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
  (void)vUnknown_ref;
  (void)nUnknown;
  (void)vKnown_ref;
  (void)nKnown;
  (void)dvKnown;
  (void)dvUnknown;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetDirectionalDerivative",
                                     "providesDirectionalDerivative=\"false\"");
}

#define NOT_ME "Co-Simulation only, no Model Exchange"

fmi2Status fmi2EnterEventMode(fmi2Component c) {
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2EnterEventMode", NOT_ME);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo* fmi2eventInfo) {
  (void)fmi2eventInfo;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2NewDiscreteStates", NOT_ME);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2EnterContinuousTimeMode", NOT_ME);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean* enterEventMode, fmi2Boolean* terminateSimulation) {
  (void)noSetFMUStatePriorToCurrentPoint;
  (void)enterEventMode;
  (void)terminateSimulation;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2CompletedIntegratorStep", NOT_ME);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
  (void)time;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2SetTime", NOT_ME);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
  (void)x;
  (void)nx;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2SetContinuousStates", NOT_ME);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
  (void)derivatives;
  (void)nx;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetDerivatives", NOT_ME);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
  (void)eventIndicators;
  (void)ni;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetEventIndicators", NOT_ME);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
  (void)x;
  (void)nx;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetContinuousStates", NOT_ME);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
  (void)x_nominal;
  (void)nx;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetNominalsOfContinuousStates", NOT_ME);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
  (void)vr;
  (void)nvr;
  (void)order;
  (void)value;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2SetRealInputDerivatives", "canInterpolateInputs=\"false\"");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
  (void)vr;
  (void)nvr;
  (void)order;
  (void)value;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=0");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  (void)noSetFMUStatePriorToCurrentPoint;
  CHECK(c);
  return (fmi2Status)fmu_do_step(INSTANCE(c), currentCommunicationPoint, communicationStepSize, NULL, "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
  (void)s;
  (void)value;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetStatus", "fmi2DoStep never returns fmi2Pending");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
  CHECK(c);
  if (s == fmi2LastSuccessfulTime && value) {
    *value = fmu_time(INSTANCE(c));
    return fmi2OK;
  }
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetRealStatus", "only fmi2LastSuccessfulTime");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) {
  (void)s;
  (void)value;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetIntegerStatus", "no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
  CHECK(c);
  if (s == fmi2Terminated && value) {
    *value = fmi2False; /* the controller never asks to stop the simulation */
    return fmi2OK;
  }
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetBooleanStatus", "only fmi2Terminated");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) {
  (void)s;
  (void)value;
  CHECK(c);
  return (fmi2Status)fmu_unsupported(INSTANCE(c), "fmi2GetStringStatus", "no string status");
}
