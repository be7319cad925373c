/* The FMU's variables as the generated table (model_variables.c, from nhfmu's variable list and
 * PARAMETER_SPECS) describes them: type, causality, variability, start value and the value check
 * of nhfmu.physics.parameters.ParameterSpec.check (the core's value_checks.h). */
#ifndef NH_VARIABLES_H
#define NH_VARIABLES_H

#include <stdbool.h>

#include "nh_common.h"
#include "pyformat.h"
#include "value_checks.h"

/* TYPE_BOOLEAN: a 0/1 flag, Boolean in FMI 3.0 and Integer in FMI 2.0 (the stability flags) */
typedef enum { TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN } VariableType;
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT, CAUSALITY_LOCAL } Causality;
typedef enum {
    VARIABILITY_CONSTANT,
    VARIABILITY_FIXED,
    VARIABILITY_TUNABLE,
    VARIABILITY_CONTINUOUS,
    VARIABILITY_DISCRETE /* an output that changes at events only (the stability flags) */
} Variability;

typedef struct {
    const char* name;
    VariableType type;
    Causality causality;
    Variability variability;
    double start;
    ValueCheck check;
} VariableInfo;

/* the generated table, in value-reference order (NUMBER_OF_VARIABLES entries) */
NH_INTERNAL extern const VariableInfo model_variables[];

NH_INTERNAL bool variable_accepts(const VariableInfo* variable, double value);
/* the refusal as the pythonfmu FMU words it:
 * "parameter m[1] = -1.0 is invalid: allowed a finite number >= 0" */
NH_INTERNAL void variable_refusal(const VariableInfo* variable, double value, Text* message);
/* a value as Python prints it: repr of a float for a Real, of an int for an Integer */
NH_INTERNAL void variable_value_text(const VariableInfo* variable, double value, Text* text);

#endif
