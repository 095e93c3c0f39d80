name: chocolate
ingredients: [chocolate, milk, sugar]
utensils: [glass, spoon]
substitutes: [cup]
