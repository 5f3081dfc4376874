"""The whole suite runs on the CPU code path every study process is pinned to (study.dispatch), set before any
test module imports torch or numpy: in-process tests train and score the bytes a ``study`` verb would."""

from study import dispatch

dispatch.impose()
