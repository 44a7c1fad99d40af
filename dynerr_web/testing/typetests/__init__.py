"""Type tests of a heading or attitude device (issue 23): a plan per device model, a record
per device, one result per planned test, analysed by :mod:`analysis.typetests`."""
