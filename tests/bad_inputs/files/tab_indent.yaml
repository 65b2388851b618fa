environment:
	boundary: 1
