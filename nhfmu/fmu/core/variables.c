#include "variables.h"

#include <math.h>

bool variable_accepts(const VariableInfo* v, double value)
{
    switch (v->check) {
    case CHECK_NONE:
        return true;
    case CHECK_FINITE:
        return isfinite(value);
    case CHECK_CHOICE:
        return isfinite(value) && value == floor(value) && value >= 1.0 && value <= v->max;
    case CHECK_REAL:
        if (!isfinite(value)) return false;
        if (v->has_min && (value < v->min || (v->min_open && value == v->min))) return false;
        if (v->has_max && (value > v->max || (v->max_open && value == v->max))) return false;
        return true;
    }
    return false;
}

void variable_value_text(const VariableInfo* v, double value, Text* text)
{
    if (v->type != TYPE_REAL && isfinite(value)) text_printf(text, "%.0f", value);
    else text_repr(text, value);
}

void variable_refusal(const VariableInfo* v, double value, Text* message)
{
    if (v->causality == CAUSALITY_INPUT) {
        text_printf(message, "input %s = ", v->name);
        variable_value_text(v, value, message);
        text_printf(message, " refused: allowed %s", v->allowed);
        return;
    }
    text_printf(message, "parameter %s = ", v->name);
    variable_value_text(v, value, message);
    text_printf(message, " is invalid: allowed %s", v->allowed);
}
