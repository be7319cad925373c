#include "value_checks.h"

#include <math.h>

bool check_accepts(const ValueCheck* check, double value)
{
    switch (check->kind) {
    case CHECK_NONE:
        return true;
    case CHECK_FINITE:
        return isfinite(value);
    case CHECK_CHOICE:
        return isfinite(value) && value == floor(value) && value >= 1.0 && value <= check->max;
    case CHECK_REAL:
        if (!isfinite(value)) return false;
        if (check->has_min && (value < check->min || (check->min_open && value == check->min))) return false;
        if (check->has_max && (value > check->max || (check->max_open && value == check->max))) return false;
        return true;
    }
    return false;
}

void value_text(bool integer, double value, Text* text)
{
    if (integer && isfinite(value)) text_printf(text, "%.0f", value);
    else text_repr(text, value);
}

void parameter_refusal(const char* name, bool integer, double value, const char* allowed, Text* message)
{
    text_printf(message, "parameter %s = ", name);
    value_text(integer, value, message);
    text_printf(message, " is invalid: allowed %s", allowed);
}
