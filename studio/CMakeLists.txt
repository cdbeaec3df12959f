# studio module: sources arrive with their issue.
