"""The Python package's own tables of the model agree with the packed FMU: the output,
input and calculated-parameter names (reflexstance.runs, typed once there because Dask
workers import the package without the repository) and the default values it reads from
the variable table (runs.variable_starts)."""
import experiments_support  # noqa: F401
from reflexstance import runs


def names(model_description, causality):
    return tuple(v.name for v in model_description.modelVariables if v.causality == causality)


def test_names_are_the_fmus(model_description):
    assert runs.OUTPUTS == names(model_description, "output")
    # M_ext is the masters' continuous moment input (coupling.master_taylor sets its
    # derivatives), not one of the per-step inputs of run()
    fmu_inputs = names(model_description, "input")
    assert set(fmu_inputs) - set(runs.INPUTS) == {"M_ext"}
    assert runs.INPUTS == tuple(n for n in fmu_inputs if n != "M_ext")
    assert runs.CALCULATED == names(model_description, "calculatedParameter")


def test_defaults_are_the_fmus_start_values(model_description):
    starts = runs.variable_starts()
    for v in model_description.modelVariables:
        expected = None if v.start is None else float(v.start)
        assert starts[v.name] == expected, v.name
    assert runs.default("kp") == 50.0 and runs.default("tau") == 0.05  # the paper's (Appendix A)
