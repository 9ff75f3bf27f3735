/*
 * FMI 3.0 API of a hydrocomp FMU, the functions of features it does not have: variables of
 * other types than Float64, binaries, clocks, intervals and shifts, adjoint and output
 * derivatives, model partitions.  They reject the call with an error status and a message.
 */
#include "hc_instance.h"

#if HC_FMI_VERSION != 3
#error "this file is the FMI 3.0 API; export.py compiles it for FMI 3.0 FMUs only"
#endif

#define HC_NO_VARIABLES(function, type, ctype, qualifier)                                   \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[],  \
                        size_t nValueReferences, qualifier ctype values[], size_t nValues) \
    {                                                                                       \
        (void)valueReferences;                                                              \
        (void)values;                                                                       \
        (void)nValues;                                                                      \
        return (fmi3Status)hc_no_variables((Instance *)instance, #function,              \
                                           nValueReferences, type);                         \
    }

#define HC_EMPTY

HC_NO_VARIABLES(fmi3GetFloat32, "Float32", fmi3Float32, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetInt8, "Int8", fmi3Int8, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetUInt8, "UInt8", fmi3UInt8, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetInt16, "Int16", fmi3Int16, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetUInt16, "UInt16", fmi3UInt16, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetInt32, "Int32", fmi3Int32, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetUInt32, "UInt32", fmi3UInt32, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetInt64, "Int64", fmi3Int64, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetUInt64, "UInt64", fmi3UInt64, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetBoolean, "Boolean", fmi3Boolean, HC_EMPTY)
HC_NO_VARIABLES(fmi3GetString, "String", fmi3String, HC_EMPTY)
HC_NO_VARIABLES(fmi3SetFloat32, "Float32", fmi3Float32, const)
HC_NO_VARIABLES(fmi3SetInt8, "Int8", fmi3Int8, const)
HC_NO_VARIABLES(fmi3SetUInt8, "UInt8", fmi3UInt8, const)
HC_NO_VARIABLES(fmi3SetInt16, "Int16", fmi3Int16, const)
HC_NO_VARIABLES(fmi3SetUInt16, "UInt16", fmi3UInt16, const)
HC_NO_VARIABLES(fmi3SetInt32, "Int32", fmi3Int32, const)
HC_NO_VARIABLES(fmi3SetUInt32, "UInt32", fmi3UInt32, const)
HC_NO_VARIABLES(fmi3SetInt64, "Int64", fmi3Int64, const)
HC_NO_VARIABLES(fmi3SetUInt64, "UInt64", fmi3UInt64, const)
HC_NO_VARIABLES(fmi3SetBoolean, "Boolean", fmi3Boolean, const)
HC_NO_VARIABLES(fmi3SetString, "String", fmi3String, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3GetBinary", nValueReferences,
                                       "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3SetBinary", nValueReferences,
                                       "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    (void)valueReferences;
    (void)values;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3GetClock", nValueReferences,
                                       "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    (void)valueReferences;
    (void)values;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3SetClock", nValueReferences,
                                       "Clock");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return (fmi3Status)hc_not_supported((Instance *)instance, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return (fmi3Status)hc_not_supported((Instance *)instance,
                                        "fmi3EnterConfigurationMode (no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return (fmi3Status)hc_not_supported((Instance *)instance,
                                        "fmi3ExitConfigurationMode (no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)intervals;
    (void)qualifiers;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3GetIntervalDecimal",
                                       nValueReferences, "Clock");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3GetIntervalFraction",
                                       nValueReferences, "Clock");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)shifts;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3GetShiftDecimal",
                                       nValueReferences, "Clock");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3GetShiftFraction",
                                       nValueReferences, "Clock");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences;
    (void)intervals;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3SetIntervalDecimal",
                                       nValueReferences, "Clock");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3SetIntervalFraction",
                                       nValueReferences, "Clock");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)shifts;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3SetShiftDecimal",
                                       nValueReferences, "Clock");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    return (fmi3Status)hc_no_variables((Instance *)instance, "fmi3SetShiftFraction",
                                       nValueReferences, "Clock");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return (fmi3Status)hc_not_supported((Instance *)instance, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference;
    (void)activationTime;
    return (fmi3Status)hc_not_supported((Instance *)instance, "fmi3ActivateModelPartition");
}
