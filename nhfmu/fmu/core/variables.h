/* The FMU's variables as the generated table (model_variables.c, from nhfmu's variable list and
 * PARAMETER_SPECS) describes them, and the value checks of nhfmu.physics.parameters.ParameterSpec.check. */
#ifndef NH_VARIABLES_H
#define NH_VARIABLES_H

#include <stdbool.h>

#include "nh_common.h"
#include "pyformat.h"

/* TYPE_BOOLEAN: a 0/1 flag, Boolean in FMI 3.0 and Integer in FMI 2.0 (the stability flags) */
typedef enum { TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN } VariableType;
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT, CAUSALITY_LOCAL } Causality;
typedef enum {
    VARIABILITY_CONSTANT,
    VARIABILITY_FIXED,
    VARIABILITY_TUNABLE,
    VARIABILITY_CONTINUOUS,
    VARIABILITY_DISCRETE /* an Integer output (the stability flags) */
} Variability;
/* how a settable value is checked: a finite real within [min, max] (bounds possibly open), a
 * choice coded 1 .. max, or (inputs) any finite number */
typedef enum { CHECK_NONE, CHECK_REAL, CHECK_CHOICE, CHECK_FINITE } CheckKind;

typedef struct {
    const char* name;
    VariableType type;
    Causality causality;
    Variability variability;
    double start;
    CheckKind check;
    bool has_min, has_max, min_open, max_open;
    double min, max;
    const char* allowed; /* the range in words, as ParameterSpec.allowed */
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
