"""Tasks: one module per task (its `TrialTask`, how a trial of it is built, its metrics), each
ending with its declaration in the task registry (`study.tasks.registry`, docs/tasks.md)."""
