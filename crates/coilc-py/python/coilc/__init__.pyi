from ._coilc import (
    CoilcError as CoilcError,
    Experiment as Experiment,
    ExperimentError as ExperimentError,
    Learner as Learner,
    Model as Model,
    Plant as Plant,
    Result as Result,
    __version__ as __version__,
    sweep as sweep,
)
