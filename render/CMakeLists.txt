# render module: sources arrive with their issue.
