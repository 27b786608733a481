"""Where the batches of a study run.

An engine runs ``function(spec_dict, members)`` for each batch of points (``members``: a list
of ``(index, values)``) and hands each batch's rows to ``collect`` as it finishes.  The
function and its arguments are plain data, so that another engine can ship them to other
processes: :class:`multileg_ros.dask_engine.DaskEngine` runs them on a Dask cluster.
"""

__all__ = ['LocalEngine']


class LocalEngine:
    """The batches one after the other in this process; the bodies of each batch run in
    parallel on ``workers`` threads (default: the cores).

    Attributes
    ----------
    workers : int or None
        Threads over a batch's bodies.
    parallel_tasks : int
        Batches that run at once (a study cuts its groups of points into at least as many).
    """

    name = 'local'
    parallel_tasks = 1

    def __init__(self, workers=None):
        self.workers = workers

    def run(self, function, spec_dict, batches, collect):
        for members in batches:
            collect(function(spec_dict, members, self.workers))
