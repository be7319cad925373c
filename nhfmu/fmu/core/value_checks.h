/* The checks of nhfmu.physics.parameters.ParameterSpec.check in C: a value's rule (a finite real
 * within [min, max], bounds possibly open; a choice coded 1 .. max; any finite number), and the
 * physical parameters' rules (the generated table model_parameters.c, from PARAMETER_SPECS) that
 * the core validates a parameter set with. No FMI in it: the FMU's variable table
 * (nhfmu/fmu/native/variables.h) holds a rule per variable. */
#ifndef NH_VALUE_CHECKS_H
#define NH_VALUE_CHECKS_H

#include <stdbool.h>

#include "nh_common.h"
#include "pyformat.h"

/* how a settable value is checked: a finite real within [min, max] (bounds possibly open), a
 * choice coded 1 .. max, or (inputs) any finite number */
typedef enum { CHECK_NONE, CHECK_REAL, CHECK_CHOICE, CHECK_FINITE } CheckKind;

typedef struct {
    CheckKind kind;
    bool has_min, has_max, min_open, max_open;
    double min, max;
    const char* allowed; /* the range in words, as ParameterSpec.allowed */
} ValueCheck;

/* a physical parameter (Parameters.flat() without N, value references 0 .. NH_PARAMETERS - 1) */
typedef struct {
    const char* name;
    bool integer; /* a choice, printed as an int */
    bool tunable;
    ValueCheck check;
} ParameterInfo;

/* the generated table, in value-reference order (NH_PARAMETERS entries) */
NH_INTERNAL extern const ParameterInfo model_parameters[];

NH_INTERNAL bool check_accepts(const ValueCheck* check, double value);
/* a value as Python prints it: repr of a float, of an int for an integer */
NH_INTERNAL void value_text(bool integer, double value, Text* text);
/* "parameter m[1] = -1.0 is invalid: allowed {allowed}" */
NH_INTERNAL void parameter_refusal(const char* name, bool integer, double value, const char* allowed,
                                   Text* message);

#endif
