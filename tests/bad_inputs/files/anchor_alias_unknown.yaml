a: &a [1]
b: *a
