# a byte-order mark, then a comment
model bom
param a = 1	# tab
