/* Compiled by tests/fmi_c_header.rs with -Werror: the official FMI 2.0 declarations and
   the header cbindgen wrote from the Rust exports, in one translation unit.

   1. fmi2Functions.h declares every function with its official type; ReflexStance.h
      declares it again as Rust exports it. A C compiler rejects two incompatible
      declarations of one function ("conflicting types").
   2. Each function is assigned to a pointer of the official fmi2...TYPE: a mismatch is an
      incompatible-pointer error under -Werror.
   3. The plain typedefs (fmi2Real, fmi2Boolean, ...) are written by cbindgen from the Rust
      types; a typedef repeated with a different type does not compile.
   4. The types Rust defines for the official enums and the callback struct must have the
      C sizes, field offsets and enumerator values: the test passes Rust's values as RS_*
      macros and they are compared here. */

#include <stddef.h>
#include "fmi2Functions.h"
#include "ReflexStance.h"

#define CHECK(name) name##TYPE *const check_##name = name;

CHECK(fmi2GetTypesPlatform)
CHECK(fmi2GetVersion)
CHECK(fmi2SetDebugLogging)
CHECK(fmi2Instantiate)
CHECK(fmi2FreeInstance)
CHECK(fmi2SetupExperiment)
CHECK(fmi2EnterInitializationMode)
CHECK(fmi2ExitInitializationMode)
CHECK(fmi2Terminate)
CHECK(fmi2Reset)
CHECK(fmi2GetReal)
CHECK(fmi2GetInteger)
CHECK(fmi2GetBoolean)
CHECK(fmi2GetString)
CHECK(fmi2SetReal)
CHECK(fmi2SetInteger)
CHECK(fmi2SetBoolean)
CHECK(fmi2SetString)
CHECK(fmi2GetFMUstate)
CHECK(fmi2SetFMUstate)
CHECK(fmi2FreeFMUstate)
CHECK(fmi2SerializedFMUstateSize)
CHECK(fmi2SerializeFMUstate)
CHECK(fmi2DeSerializeFMUstate)
CHECK(fmi2GetDirectionalDerivative)
CHECK(fmi2SetRealInputDerivatives)
CHECK(fmi2GetRealOutputDerivatives)
CHECK(fmi2DoStep)
CHECK(fmi2CancelStep)
CHECK(fmi2GetStatus)
CHECK(fmi2GetRealStatus)
CHECK(fmi2GetIntegerStatus)
CHECK(fmi2GetBooleanStatus)
CHECK(fmi2GetStringStatus)

/* Exactly 34: the Rust test counts the CHECK lines too. */

_Static_assert(sizeof(fmi2Status) == RS_SIZEOF_STATUS, "fmi2Status size");
_Static_assert(sizeof(fmi2Type) == RS_SIZEOF_TYPE, "fmi2Type size");
_Static_assert(sizeof(fmi2StatusKind) == RS_SIZEOF_STATUS_KIND, "fmi2StatusKind size");
_Static_assert(sizeof(fmi2CallbackFunctions) == RS_SIZEOF_CALLBACKS, "fmi2CallbackFunctions size");
_Static_assert(offsetof(fmi2CallbackFunctions, logger) == RS_OFFSET_LOGGER, "logger offset");
_Static_assert(offsetof(fmi2CallbackFunctions, allocateMemory) == RS_OFFSET_ALLOCATE, "allocateMemory offset");
_Static_assert(offsetof(fmi2CallbackFunctions, freeMemory) == RS_OFFSET_FREE, "freeMemory offset");
_Static_assert(offsetof(fmi2CallbackFunctions, stepFinished) == RS_OFFSET_STEP_FINISHED, "stepFinished offset");
_Static_assert(offsetof(fmi2CallbackFunctions, componentEnvironment) == RS_OFFSET_ENVIRONMENT, "componentEnvironment offset");

_Static_assert(fmi2OK == RS_FMI2_OK, "fmi2OK");
_Static_assert(fmi2Warning == RS_FMI2_WARNING, "fmi2Warning");
_Static_assert(fmi2Discard == RS_FMI2_DISCARD, "fmi2Discard");
_Static_assert(fmi2Error == RS_FMI2_ERROR, "fmi2Error");
_Static_assert(fmi2Fatal == RS_FMI2_FATAL, "fmi2Fatal");
_Static_assert(fmi2Pending == RS_FMI2_PENDING, "fmi2Pending");
_Static_assert(fmi2CoSimulation == RS_FMI2_COSIMULATION, "fmi2CoSimulation");
_Static_assert(fmi2ModelExchange == RS_FMI2_MODEL_EXCHANGE, "fmi2ModelExchange");
_Static_assert(fmi2DoStepStatus == RS_FMI2_DO_STEP_STATUS, "fmi2DoStepStatus");
_Static_assert(fmi2PendingStatus == RS_FMI2_PENDING_STATUS, "fmi2PendingStatus");
_Static_assert(fmi2LastSuccessfulTime == RS_FMI2_LAST_SUCCESSFUL_TIME, "fmi2LastSuccessfulTime");
_Static_assert(fmi2Terminated == RS_FMI2_TERMINATED, "fmi2Terminated");
