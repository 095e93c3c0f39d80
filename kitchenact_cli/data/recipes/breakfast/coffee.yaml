# Breakfast Actions: coffee
name: coffee
ingredients: [coffee, milk, sugar]
utensils: [cup, spoon]
substitutes: [glass]
average_time: 60
