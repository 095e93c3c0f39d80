name: coffee
ingredients: [coffee, milk, sugar]
utensils: [cup, spoon]
substitutes: [glass]
