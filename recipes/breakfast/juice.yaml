# Breakfast Actions: juice (fresh orange juice)
name: juice
ingredients: [orange, juice]
utensils: [knife, squeezer, glass]
substitutes: [cup, plate]
average_time: 120
