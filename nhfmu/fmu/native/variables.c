#include "variables.h"

bool variable_accepts(const VariableInfo* v, double value)
{
    return check_accepts(&v->check, value);
}

void variable_value_text(const VariableInfo* v, double value, Text* text)
{
    value_text(v->type != TYPE_REAL, value, text);
}

void variable_refusal(const VariableInfo* v, double value, Text* message)
{
    if (v->causality == CAUSALITY_INPUT) {
        text_printf(message, "input %s = ", v->name);
        variable_value_text(v, value, message);
        text_printf(message, " refused: allowed %s", v->check.allowed);
        return;
    }
    parameter_refusal(v->name, v->type != TYPE_REAL, value, v->check.allowed, message);
}
