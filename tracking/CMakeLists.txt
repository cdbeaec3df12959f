# tracking module: sources arrive with their issue.
