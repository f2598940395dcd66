format: ahead-run
agent: ahead
