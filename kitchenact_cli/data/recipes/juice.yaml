name: juice
ingredients: [juice]
utensils: [glass]
substitutes: [cup]
