# Applications are added by their issues.
